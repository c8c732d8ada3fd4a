// SPDX-License-Identifier: MIT
// rfcamd's configuration: the shipped files load, every kind of bad input is an error naming the key.
#include "config.hpp"
#include "daemon.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>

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

namespace {

std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

void spit(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::trunc);
    out << text;
}

/// A folder with rfcamd.toml, a rig file and (optionally) a calibration file.
struct NoiseFiles {
    std::string dir, config, rig, calibration;
    NoiseFiles() {
        dir = (std::filesystem::temp_directory_path() / ("rfcam-noise-config-" + std::to_string(::getpid()))).string();
        std::filesystem::create_directories(dir);
        config = dir + "/rfcamd.toml";
        rig = dir + "/rig.toml";
        calibration = dir + "/calibration.toml";
        spit(config, "[camera]\nbackend = \"virtual-rig\"\n[rig]\nfile = \"rig.toml\"\n[calibration]\nfile = \"calibration.toml\"\n");
        spit(rig, slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    }
    ~NoiseFiles() { std::filesystem::remove_all(dir); }
    /// The sample calibration with its [noise] table replaced (empty: none).
    void write_calibration(const std::string& noise) {
        std::string text = slurp(RFCAM_SOURCE_DIR "/config/calibration-sample.toml");
        const auto p = text.find("\n# The camera's temporal noise");
        REQUIRE(p != std::string::npos);
        spit(calibration, text.substr(0, p + 1) + noise);
    }
};

const std::string kRigNoise = "\n[noise]\nanalog_gain = 2.0\nlevel = [20, 120, 220]\nsigma = [2.9, 2.1, 1.8]\n";

} // namespace

TEST_CASE("config: the noise curve comes from the calibration file, else the rig file, else the default sensor") {
    NoiseFiles f;
    DaemonConfig c;
    // Neither has one (calibration.file not there yet): the default sensor, no warning.
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == rfcam::NoiseCurve::default_sensor().level);
    CHECK(c.noise_source.find("default sensor") != std::string::npos);
    CHECK(c.noise_warning.empty());

    // The rig file's [noise].
    spit(f.rig, slurp(f.rig) + kRigNoise);
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{20.0f, 120.0f, 220.0f});
    CHECK(c.noise.analog_gain == 2.0);
    CHECK(c.noise_source.find("rig file " + f.rig) == 0);
    CHECK(c.noise_warning.empty());

    // A calibration file with [noise] takes precedence.
    f.write_calibration("[noise]\nanalog_gain = 1.0\nlevel = [16, 64, 224]\nsigma_r = [2.1, 1.5, 1.2]\n"
                        "sigma_g = [2.0, 1.5, 1.2]\nsigma_b = [2.2, 1.5, 1.2]\n");
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{16.0f, 64.0f, 224.0f});
    CHECK(c.noise.sigma[2][0] == 2.2f);
    CHECK(c.noise_source.find("calibration file " + f.calibration) == 0);
    CHECK(c.noise_warning.empty());

    // A calibration file without [noise] (from before the noise measurement): the rig file's, with a warning.
    f.write_calibration("");
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{20.0f, 120.0f, 220.0f});
    CHECK(c.noise_warning.find(f.calibration + " has no [noise]") == 0);
    CHECK(c.noise_warning.find("rig file") != std::string::npos);
    CHECK(c.noise_warning.find('\n') == std::string::npos);
    // ... and without the rig's either: the default sensor's, with a warning.
    spit(f.rig, slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == rfcam::NoiseCurve::default_sensor().level);
    CHECK(c.noise_warning.find("default sensor") != std::string::npos);
}

TEST_CASE("config: a bad noise curve is a startup error naming the file") {
    NoiseFiles f;
    DaemonConfig c;
    struct Case {
        std::string noise, expect;
    } cases[] = {
        {"[noise]\nlevel = [16, 64]\nsigma = [2.0, -1.0]\n", "noise.sigma: noise curve: sigma -1"},
        {"[noise]\nlevel = [64, 16]\nsigma = [2.0, 1.5]\n", "noise.level: noise curve: levels must strictly increase"},
        {"[noise]\nlevel = [16, 64]\nsigma_r = [2.0, 1.5]\nsigma_g = [2.0]\nsigma_b = [2.0, 1.5]\n", "noise.sigma_g"},
    };
    for (const Case& k : cases) {
        CAPTURE(k.noise);
        f.write_calibration(k.noise);
        const std::string e = load_daemon_config(f.config, c);
        CAPTURE(e);
        CHECK(e.find(f.config + ": calibration.file: " + f.calibration + ": ") == 0);
        CHECK(e.find(k.expect) != std::string::npos);
        CHECK(e.find('\n') == std::string::npos);
    }
    // The rig file's [noise] likewise.
    f.write_calibration("");
    spit(f.rig, slurp(f.rig) + "\n[noise]\nlevel = [16, 64]\nsigma = [2.0, 0.0]\n");
    const std::string e = load_daemon_config(f.config, c);
    CHECK(e.find(f.config + ": rig.file: " + f.rig + ": noise.sigma: noise curve: sigma 0") == 0);

    // A daemon given a parsed configuration (no load_daemon_config) selects at start, and refuses the same.
    spit(f.rig, slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    f.write_calibration("[noise]\nlevel = [16, 16]\nsigma = [2.0, 1.5]\n");
    DaemonConfig parsed;
    REQUIRE(parse_daemon_config("[camera]\nbackend = \"virtual-rig\"\n[calibration]\nfile = \"calibration.toml\"\n",
                                f.config, f.dir, parsed) == "");
    REQUIRE(rfcam::load_rig_file(f.rig, parsed.rig) == "");
    Daemon d(parsed);
    CHECK(d.start() < 0);
    CHECK(d.error().find(f.config + ": calibration.file: " + f.calibration + ": noise.level") == 0);
}
