// SPDX-License-Identifier: MIT
// rfcamd's configuration: the shipped files load, every kind of bad input is an error naming the key.
#include "config.hpp"

#include <doctest/doctest.h>

using namespace rfcam::daemon;

namespace {
std::string parse(const std::string& text) {
    DaemonConfig c;
    return parse_daemon_config(text, "t.toml", ".", c);
}
} // namespace

TEST_CASE("config: the shipped sim.toml and rfcamd.toml load and validate") {
    DaemonConfig sim, hw;
    CHECK(load_daemon_config(RFCAM_SOURCE_DIR "/config/sim.toml", sim) == "");
    CHECK(sim.camera.backend == "virtual-rig");
    CHECK(sim.server.port == 7878);
    CHECK(sim.rig.rig.size() == 8);
    CHECK(load_daemon_config(RFCAM_SOURCE_DIR "/config/rfcamd.toml", hw) == "");
    CHECK(hw.camera.backend == "libcamera");
    CHECK(hw.led.link == "serial");
}

TEST_CASE("config: errors name the file and the key") {
    CHECK(parse("") == "");
    CHECK(parse("[camera]\nfps = -1\n").find("t.toml: camera.fps: must be in") == 0);
    CHECK(parse("[camera]\nwidth = \"wide\"\n") == "t.toml: camera.width: must be an integer");
    CHECK(parse("[camera]\nbackend = \"v4l2\"\n").find("camera.backend: must be one of") != std::string::npos);
    CHECK(parse("[camera]\ncolour = 1\n") == "t.toml: camera.colour: unknown key");
    CHECK(parse("[cmaera]\n") == "t.toml: cmaera: unknown key");
    CHECK(parse("[server]\nport = 70000\n").find("server.port: must be in 0..65535 (got 70000)") != std::string::npos);
    CHECK(parse("[server]\nbind = \"localhost:1\"\n").find("server.bind: must be an IPv4 address") != std::string::npos);
    CHECK(parse("[virtual_rig.faults]\nmcu_reset_at = [1, -2]\n").find("virtual_rig.faults.mcu_reset_at") != std::string::npos);
    CHECK(parse("[log.categories]\nnet = \"debug\"\n").find("log.categories.net: unknown log category") != std::string::npos);
    CHECK(parse("[camera]\nbackend = \"libcamera\"\n").find("camera.exposure_us: must be set") != std::string::npos);
    CHECK(parse("[camera]\nbackend = \"libcamera\"\nexposure_us = 5000\n[led]\nlink = \"virtual\"\n").find("led.link") !=
          std::string::npos);
    CHECK(parse("camera = 3\n") == "t.toml: camera: must be a table");
    CHECK(parse("[camera\n").find("t.toml: line 1:") == 0);
    CHECK(parse(std::string("\x00\xff\xfe garbage", 12)).find("t.toml:") == 0);
}

TEST_CASE("config: [console] and [calibration]") {
    DaemonConfig c;
    CHECK(parse_daemon_config("", "t.toml", "/etc/rfcam", c) == "");
    CHECK(c.console.device.empty()); // no console by default
    CHECK(c.console.baud == 115200);
    CHECK(c.calibration.file.empty());
    CHECK(parse_daemon_config("[console]\ndevice = \"/dev/ttyGS0\"\nbaud = 921600\necho = true\n[calibration]\n"
                              "file = \"calibration.toml\"\n",
                              "t.toml", "/etc/rfcam", c) == "");
    CHECK(c.console.device == "/dev/ttyGS0");
    CHECK(c.console.baud == 921600);
    CHECK(c.console.echo);
    CHECK(c.calibration.file == "/etc/rfcam/calibration.toml"); // relative to the config file
    CHECK(parse("[console]\nbaud = 10\n").find("t.toml: console.baud: must be in 1200..4000000") == 0);
    CHECK(parse("[console]\ndevice = \"ttyGS0\"\n").find("t.toml: console.device: must be an absolute tty path") == 0);
    CHECK(parse("[console]\necho = 1\n") == "t.toml: console.echo: must be true or false");
    CHECK(parse("[console]\nspeed = 1\n") == "t.toml: console.speed: unknown key");
    CHECK(parse("[calibration]\nfile = 3\n") == "t.toml: calibration.file: must be a string");
    DaemonConfig sim;
    CHECK(load_daemon_config(RFCAM_SOURCE_DIR "/config/sim.toml", sim) == "");
    CHECK(sim.console.device.empty()); // the shipped sim config runs without a console
}

TEST_CASE("config: a missing file or rig file is a clear error") {
    DaemonConfig c;
    CHECK(load_daemon_config("/nonexistent/rfcamd.toml", c).find("/nonexistent/rfcamd.toml: cannot read") == 0);
}
