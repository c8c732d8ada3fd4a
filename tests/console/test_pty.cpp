// SPDX-License-Identifier: MIT
// A whole console session over a pty: help, status, set + save, calibrate with progress, garbage, hangup.
#include "atomic_file.hpp"
#include "calibration_file.hpp"
#include "console_test_util.hpp"
#include "serial_console.hpp"

#include "../pty_terminal.hpp"

#include <doctest/doctest.h>

#include <chrono>
#include <cstdlib>
#include <fcntl.h>
#include <poll.h>
#include <random>
#include <unistd.h>

using namespace rfcam;
using namespace rfcam::console;

namespace {

using Terminal = rfcam::test_support::PtyTerminal;

} // namespace

TEST_CASE("a whole console session over a pty, garbage in between, and a hangup") {
    const std::string dir = test::temp_dir("pty");
    SimConsoleBackend backend(test::backend_options(dir, 5)); // 5 ms a frame: calibration takes ~1 s
    REQUIRE(backend.init() == "");
    auto term = std::make_unique<Terminal>();
    // The console opens a fixed path, as it would /dev/ttyGS0; re-pointing
    // the link later stands in for the device coming back after a hangup.
    const std::string link = dir + "/console-tty";
    REQUIRE(::symlink(term->slave.c_str(), link.c_str()) == 0);
    SerialConsole::Options opt;
    opt.path = link;
    opt.reopen_ms = 50;
    SerialConsole console(backend, opt);
    REQUIRE(console.start() == "");
    term->until("rfcam> ", 0); // the greeting

    std::string r = term->command("help");
    CHECK(r.find("calibrate [dry-run]") != std::string::npos);
    CHECK(r.find("pattern H|HBAR|off") != std::string::npos);

    // Binary noise with no line end, then a command on the same line: one error.
    std::mt19937 rng(3);
    std::string noise;
    for (int i = 0; i < 300; ++i) {
        char c = static_cast<char>(rng() & 0xff);
        if (c == '\r' || c == '\n' || c == 0x03 || c == 0x08 || c == 0x7f || (c >= 0x20 && c <= 0x7e)) c = '\x01';
        noise.push_back(c);
    }
    r = term->command(noise + "status");
    CHECK_MESSAGE(r.find(" non-printable byte(s), ignored\r\nrfcam> ") != std::string::npos, r);
    CHECK(r.find("state:") == std::string::npos); // the noisy line was not run
    // Pure noise lines are counted, not answered.
    term->send(noise + "\n" + noise + "\n");
    r = term->command("status");
    CHECK(r.find("state: streaming") != std::string::npos);
    CHECK(r.find("error") == std::string::npos);

    // A very long line: one error line, no crash, and the console still answers.
    r = term->command(std::string(5000, 'A'));
    CHECK(r.find("error: line too long (more than 256 bytes), discarded\r\n") != std::string::npos);
    CHECK(r.find("rfcam> ") == r.size() - 7);

    // A partial line completed later, and CR-only line ends.
    std::size_t from = term->seen.size();
    term->send("set camera.e");
    term->send("xposure_ms 12.5\r");
    r = term->until("rfcam> ", from);
    CHECK(r.find("ok: camera.exposure_ms = 12.5 (not saved") != std::string::npos);
    r = term->command("set camera.exposure_ms -1", "\r");
    CHECK(r.find("error: set: camera.exposure_ms must be a number") != std::string::npos);
    r = term->command("save", "\n");
    CHECK(r.find("ok: saved " + dir + "/rfcamd.toml") != std::string::npos);
    std::string saved;
    REQUIRE(calib::read_file(dir + "/rfcamd.toml", saved) == "");
    CHECK(saved.find("exposure_ms = 12.5") != std::string::npos);

    // Calibrate: progress streams while the console stays responsive.
    r = term->command("calibrate");
    CHECK(r.find("ok: calibration started") != std::string::npos);
    r = term->command("status");
    CHECK(r.find("calibration: running; last step:") != std::string::npos);
    r = term->command(std::string("\x01\x02\xfe garbage during calibration \x7f"), "\n");
    CHECK(r.find("error: line has 3 non-printable byte(s), ignored") != std::string::npos);
    r = term->command("led 1");
    CHECK(r.find("error: led: calibration is running") != std::string::npos);
    from = term->seen.size();
    const std::string progress = term->until("[calibrate] done", from, 60000);
    term->until("rfcam> ", from);
    int lines = 0;
    for (auto p = progress.find("[calibrate] "); p != std::string::npos; p = progress.find("[calibrate] ", p + 1)) ++lines;
    CHECK_MESSAGE(lines >= 30, progress);
    CHECK(progress.find("[calibrate] sweep R, all LEDs") != std::string::npos);
    CHECK(progress.find("[calibrate] LED 7: fit residual") != std::string::npos);
    CHECK(progress.find("[calibrate] uploaded: patterns H and H-bar") != std::string::npos);

    // What calibrate wrote: every LED measured within 3 degrees; the MCU has both slots.
    calib::CalibrationData cal;
    REQUIRE(calib::load_calibration_file(dir + "/calibration.toml", cal) == "");
    REQUIRE(cal.leds.size() == 8);
    for (const calib::LedCalibration& l : cal.leds) {
        CHECK(angle_distance_deg(l.h_hue_deg, l.hue_deg) <= 3.0);
        CHECK(angle_distance_deg(l.hbar_hue_deg, l.hue_deg + 180.0) <= 3.0);
    }
    r = term->command("status");
    CHECK(r.find("patterns valid 0x3") != std::string::npos);
    CHECK(r.find("calibration: idle; last: done") != std::string::npos);
    r = term->command("health");
    CHECK(r.find("mcu.uploads 1") != std::string::npos);
    CHECK(r.find("console.overlong_lines 1") != std::string::npos);
    CHECK(r.find("console.noise_lines 2") != std::string::npos);

    // Hangup: the terminal goes away, the device comes back at the same path.
    term->hang_up();
    for (int i = 0; i < 100 && console.connected(); ++i) ::usleep(10000);
    CHECK_FALSE(console.connected());
    auto term2 = std::make_unique<Terminal>();
    ::unlink(link.c_str());
    REQUIRE(::symlink(term2->slave.c_str(), link.c_str()) == 0);
    term2->until("rfcam> ", 0, 5000); // greeted again on reconnect
    r = term2->command("get camera.exposure_ms");
    CHECK(r.find("camera.exposure_ms = 12.5") != std::string::npos);
    CHECK(console.counters().hangups >= 1);
    CHECK(console.counters().reopens >= 1);
    console.stop();
    std::filesystem::remove_all(dir);
}

TEST_CASE("a missing tty path is a clear error") {
    SimConsoleBackend backend(test::backend_options(test::temp_dir("missing")));
    SerialConsole::Options opt;
    opt.path = "/dev/does-not-exist-rfcam";
    SerialConsole console(backend, opt);
    const std::string e = console.start();
    CHECK(e.find("/dev/does-not-exist-rfcam: No such file or directory") != std::string::npos);
    opt.path = "/dev/null";
    SerialConsole not_tty(backend, opt);
    CHECK(not_tty.start().find("is not a tty") != std::string::npos);
}
