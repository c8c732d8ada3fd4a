// SPDX-License-Identifier: MIT
// The systemd unit passes `systemd-analyze verify` where that tool exists; the boot files are in place.
#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <unistd.h>

TEST_CASE("systemd: unit - sysusers - tmpfiles and udev files exist and say what the daemon needs") {
    std::ifstream unit(RFCAM_SOURCE_DIR "/systemd/rfcamd.service");
    REQUIRE(unit);
    std::stringstream ss;
    ss << unit.rdbuf();
    const std::string u = ss.str();
    for (const char* key : {"Type=notify", "WatchdogSec=", "Restart=on-failure", "User=rfcamd",
                            "SupplementaryGroups=video gpio dialout", "DeviceAllow=char-video4linux",
                            "DeviceAllow=char-gpiochip", "DeviceAllow=char-ttyACM", "ProtectSystem=strict"})
        CHECK_MESSAGE(u.find(key) != std::string::npos, key);
    for (const char* f : {"/systemd/rfcamd.sysusers", "/systemd/rfcamd.tmpfiles", "/systemd/99-rfcamd.rules"})
        CHECK_MESSAGE(std::ifstream(std::string(RFCAM_SOURCE_DIR) + f).good(), f);
}

TEST_CASE("systemd: systemd-analyze verify accepts the unit") {
    if (std::system("command -v systemd-analyze >/dev/null 2>&1") != 0) {
        MESSAGE("systemd-analyze not installed: skipped");
        return;
    }
    // verify checks that ExecStart's binary exists: point a copy of the unit at the built one.
    const std::string dir = "/tmp/rfcamd-unit-" + std::to_string(::getpid());
    std::ifstream in(RFCAM_SOURCE_DIR "/systemd/rfcamd.service");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string u = ss.str();
    for (std::size_t p; (p = u.find("/usr/bin/rfcamd")) != std::string::npos;) u.replace(p, 15, RFCAMD_PATH);
    std::system(("mkdir -p " + dir).c_str());
    std::ofstream(dir + "/rfcamd.service") << u;
    const std::string cmd = "systemd-analyze verify " + dir + "/rfcamd.service > " + dir + "/out.txt 2>&1";
    const int rc = std::system(cmd.c_str());
    std::ifstream out(dir + "/out.txt");
    std::stringstream os;
    os << out.rdbuf();
    // Lines about other units on this machine are not ours; only rfcamd.service matters.
    std::string ours;
    std::istringstream lines(os.str());
    for (std::string l; std::getline(lines, l);)
        if (l.find("rfcamd.service") != std::string::npos) ours += l + "\n";
    INFO(os.str());
    CHECK(ours.empty());
    (void)rc;
    std::system(("rm -rf " + dir).c_str());
}
