// SPDX-License-Identifier: MIT
// rfcamd's configuration: the shipped files load, every kind of bad input is an error naming the key.
#include "config.hpp"
#include "daemon.hpp"
#include "../appliance/run_tool.hpp" // TempDir
#include "calibration_file.hpp"
#include "daemon_test_util.hpp"
#include "image_io.hpp"
#include "read_file.hpp"
#include "rfcam/camera/replay_camera.hpp"
#include "rfcam/rig/capture.hpp"
#include "rig_file.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

using namespace rfcam::daemon;
namespace dtest = rfcam::dtest;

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
    CHECK(parse("[camera]\ntone = \"log\"\n").find("t.toml: camera.tone: must be one of \"srgb\", \"gamma\", \"linear\"") == 0);
    CHECK(parse("[camera]\ngamma = 0\n").find("t.toml: camera.gamma: must be in") == 0);
    CHECK(parse("[camera]\nunmix_colour = 1\n") == "t.toml: camera.unmix_colour: must be true or false");
    CHECK(parse("[virtual_rig]\nisp = \"vivid\"\n").find("t.toml: virtual_rig.isp: must be one of \"none\", \"imx296\"") == 0);
    CHECK(parse("[cmaera]\n") == "t.toml: cmaera: unknown key");
    CHECK(parse("[server]\nport = 70000\n").find("server.port: must be in 0..65535 (got 70000)") != std::string::npos);
    CHECK(parse("[server]\nbind = \"localhost:1\"\n").find("server.bind: must be an IPv4 address") != std::string::npos);
    CHECK(parse("[virtual_rig.faults]\nmcu_reset_at = [1, -2]\n").find("virtual_rig.faults.mcu_reset_at") != std::string::npos);
    CHECK(parse("[log.categories]\nnet = \"debug\"\n").find("log.categories.net: unknown log category") != std::string::npos);
    CHECK(parse("[camera]\nbackend = \"libcamera\"\n").find("camera.exposure_us: must be set") != std::string::npos);
    CHECK(parse("[camera]\nbackend = \"libcamera\"\nexposure_us = 5000\n[led]\nlink = \"virtual\"\n").find("led.link") !=
          std::string::npos);
    CHECK(parse("[pipeline]\naverage_pairs = 0\n").find("t.toml: pipeline.average_pairs: must be in 1..256 (got 0)") == 0);
    CHECK(parse("[pipeline]\naverage_pairs = 1.5\n") == "t.toml: pipeline.average_pairs: must be an integer");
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

void spit(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::trunc);
    out << text;
}

/// A folder with rfcamd.toml, a rig file and (optionally) a calibration file.
struct NoiseFiles {
    rfcam::test::TempDir tmp;
    std::string dir = tmp.path.string(), config, rig, calibration;
    NoiseFiles() {
        config = dir + "/rfcamd.toml";
        rig = dir + "/rig.toml";
        calibration = dir + "/calibration.toml";
        spit(config, "[camera]\nbackend = \"virtual-rig\"\n[rig]\nfile = \"rig.toml\"\n[calibration]\nfile = \"calibration.toml\"\n");
        spit(rig, dtest::slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    }
    /// The sample calibration with its [noise] table replaced (empty: none).
    void write_calibration(const std::string& noise) {
        std::string text = dtest::slurp(RFCAM_SOURCE_DIR "/config/calibration-sample.toml");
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
    CHECK(c.noise_is_default()); // rfcamd estimates it from the first pair (pipeline.estimate_noise, on by default)
    CHECK(c.pipeline.estimate_noise);

    // The rig file's [noise].
    spit(f.rig, dtest::slurp(f.rig) + kRigNoise);
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{20.0f, 120.0f, 220.0f});
    CHECK(c.noise.analog_gain == 2.0);
    CHECK(c.noise_source.find("rig file " + f.rig) == 0);
    CHECK(c.noise_origin == DaemonConfig::NoiseOrigin::Rig);
    CHECK(c.noise_warning.empty());
    CHECK_FALSE(c.noise_is_default());

    CHECK(c.rig.params.two_shot.ring_chroma == 1.0f); // no calibration yet

    // A calibration file with [noise] takes precedence.
    f.write_calibration("[noise]\nanalog_gain = 1.0\nlevel = [16, 64, 224]\nsigma_r = [2.1, 1.5, 1.2]\n"
                        "sigma_g = [2.0, 1.5, 1.2]\nsigma_b = [2.2, 1.5, 1.2]\n");
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{16.0f, 64.0f, 224.0f});
    CHECK(c.noise.sigma[2][0] == 2.2f);
    // Its common saturation gives the ring's chroma (the sample's 0.9976).
    CHECK(c.rig.params.two_shot.ring_chroma == doctest::Approx(0.9976283 / (2.0 - 0.9976283)).epsilon(1e-5));
    CHECK(c.noise_source.find("calibration file " + f.calibration) == 0);
    CHECK(c.noise_origin == DaemonConfig::NoiseOrigin::Calibration);
    CHECK(c.noise_warning.empty());
    CHECK_FALSE(c.noise_is_default());

    // A calibration file without [noise] (from before the noise measurement): the rig file's, with a warning.
    f.write_calibration("");
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == std::vector<float>{20.0f, 120.0f, 220.0f});
    CHECK(c.noise_warning.find(f.calibration + " has no [noise]") == 0);
    CHECK(c.noise_warning.find("rig file") != std::string::npos);
    CHECK(c.noise_warning.find('\n') == std::string::npos);
    CHECK_FALSE(c.noise_is_default());
    // ... and without the rig's either: the default sensor's, with a warning.
    spit(f.rig, dtest::slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK(c.noise.level == rfcam::NoiseCurve::default_sensor().level);
    CHECK(c.noise_warning.find("default sensor") != std::string::npos);
    CHECK(c.noise_is_default());
    // pipeline.estimate_noise = false keeps the default sensor's.
    spit(f.config, dtest::slurp(f.config) + "[pipeline]\nestimate_noise = false\n");
    REQUIRE(load_daemon_config(f.config, c) == "");
    CHECK_FALSE(c.pipeline.estimate_noise);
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
    spit(f.rig, dtest::slurp(f.rig) + "\n[noise]\nlevel = [16, 64]\nsigma = [2.0, 0.0]\n");
    const std::string e = load_daemon_config(f.config, c);
    CHECK(e.find(f.config + ": rig.file: " + f.rig + ": noise.sigma: noise curve: sigma 0") == 0);

    // A daemon given a parsed configuration (no load_daemon_config) selects at start, and refuses the same.
    spit(f.rig, dtest::slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
    f.write_calibration("[noise]\nlevel = [16, 16]\nsigma = [2.0, 1.5]\n");
    DaemonConfig parsed;
    REQUIRE(parse_daemon_config("[camera]\nbackend = \"virtual-rig\"\n[calibration]\nfile = \"calibration.toml\"\n",
                                f.config, f.dir, parsed) == "");
    REQUIRE(rfcam::load_rig_file(f.rig, parsed.rig) == "");
    Daemon d(parsed);
    CHECK(d.start() < 0);
    CHECK(d.error().find(f.config + ": calibration.file: " + f.calibration + ": noise.level") == 0);
}

namespace {

using dtest::RunResult;

/// Runs rfcamd with `args` (a bad configuration must stop it before it serves: `timeout` guards the test).
RunResult run_rfcamd(const std::string& args) { return dtest::run_command(std::string(RFCAMD_CMD) + " " + args, 20); }

/// A folder with a rig file, one 32x24 replay frame and the configurations the test writes.
struct CheckFiles {
    rfcam::test::TempDir tmp;
    std::string dir = tmp.path.string();
    CheckFiles() {
        std::filesystem::create_directories(dir + "/replay");
        spit(dir + "/rig.toml", dtest::slurp(RFCAM_SOURCE_DIR "/config/rig-8.toml"));
        rfcam::ColorImage img(32, 24);
        REQUIRE(rfcam::save_color_png(dir + "/replay/f0.png", img) == "");
    }
    std::string config(const std::string& name, const std::string& text) const {
        const std::string path = dir + "/" + name;
        spit(path, "[rig]\nfile = \"rig.toml\"\n[server]\nport = 0\n" + text);
        return path;
    }
    void manifest(const std::string& text) const { spit(dir + "/replay/manifest.toml", text); }
};

const std::string kReplay = "[camera]\nbackend = \"replay\"\nreplay_dir = \"replay\"\n[led]\nlink = \"replay\"\n";
const std::string kFrame = "[[frame]]\nfile = \"f0.png\"\nslot = 0\n";

} // namespace

TEST_CASE("rfcamd --check runs every validation of the start - both exit 2 with one line naming the file and key") {
    CheckFiles f;
    f.manifest("fps = 10\n" + kFrame);
    const std::string m = "camera.replay_dir: " + f.dir + "/replay/manifest.toml: ";
    struct Case {
        std::string name, config, manifest, expect;
    } cases[] = {
        // Passed --check before, then failed at start (or was undefined behaviour in the frame period).
        {"tiny-fps.toml", "[camera]\nfps = 1e-300\n", "", "camera.fps: must be in [0.1, 120] (got 1e-300)"},
        {"slow-fps.toml", "[camera]\nfps = 0.05\n", "", "camera.fps: must be in [0.1, 120] (got 0.05)"},
        {"nan-fps.toml", "[camera]\nfps = nan\n", "", "camera.fps: must be in [0.1, 120] (got nan)"},
        {"scene.toml", "[virtual_rig]\nscene = \"nope\"\n", "", "virtual_rig.scene: unknown scene 'nope' ("},
        {"exposure.toml", "[camera]\nfps = 15.0\nexposure_us = 60000\n", "",
         "camera.fps: 15.000000 fps leaves no room for the 60000 us exposure"},
        {"delay.toml", "[camera]\nexposure_us = 200\n[led]\nflash_delay_us = 300\n", "",
         "led.flash_delay_us: 300 us is longer than the 200 us exposure"},
        {"window.toml", "[camera]\nexposure_us = 40000\n[led]\nflash_window_us = 30000\n", "",
         "led.flash_window_us: 30000 us, outside the MCU's 100..20000 us"},
        {"truth-log.toml", "[virtual_rig]\ntruth_log = \"nowhere/truth.txt\"\n", "",
         "virtual_rig.truth_log: cannot write " + f.dir + "/nowhere/truth.txt (" + f.dir + "/nowhere: No such file or directory)"},
        {"short-window.toml", "[camera]\nexposure_us = 650\n", "",
         "led.flash_window_us: 0 (exposure - 2 x delay) gives 50 us, outside the MCU's 100..20000 us"},
        // Every replay-manifest error, with the manifest's own key.
        {"replay-nan.toml", kReplay, "fps = nan\n" + kFrame, m + "fps: must be a number in (0, 1000] (got nan)"},
        {"replay-key.toml", kReplay, "fps = 10\nbogus = 1\n" + kFrame, m + "bogus: unknown key"},
        {"replay-slot.toml", kReplay, "fps = 10\n[[frame]]\nfile = \"f0.png\"\nslot = 5\n",
         m + "frame[0].slot: must be 0 (H) or 1 (H-bar)"},
        {"replay-file.toml", kReplay, "fps = 10\n[[frame]]\nfile = \"missing.png\"\nslot = 0\n", m + "frame[0].file: "},
        {"replay-none.toml", kReplay, "fps = 10\n", m + "frame: at least one [[frame]] is needed"},
        {"replay-syntax.toml", kReplay, "fps = = 10\n", m},
    };
    for (const Case& c : cases) {
        CAPTURE(c.name);
        const std::string path = f.config(c.name, c.config);
        f.manifest(c.manifest.empty() ? "fps = 10\n" + kFrame : c.manifest);
        for (const char* mode : {" --check", ""}) {
            CAPTURE(mode);
            const RunResult r = run_rfcamd("--config " + path + mode);
            CHECK(r.exit_code == 2);
            CHECK(r.output.find(path + ": " + c.expect) != std::string::npos);
            CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
        }
    }
    // What passes --check starts: a good replay and a good virtual rig.
    f.manifest("fps = 10\n" + kFrame);
    const RunResult ok = run_rfcamd("--config " + f.config("replay.toml", kReplay) + " --check");
    CHECK(ok.exit_code == 0);
    CHECK(ok.output == f.dir + "/replay.toml: ok\n");
    CHECK(run_rfcamd("--config " + f.config("virtual.toml", "") + " --check").exit_code == 0);
}

TEST_CASE("config: check_startup refuses what the start would, without a device") {
    CheckFiles f;
    DaemonConfig c;
    REQUIRE(load_daemon_config(f.config("ok.toml", ""), c) == "");
    CHECK(check_startup(c) == "");
    // The libcamera backend: no camera is opened, the LED timing is still checked.
    REQUIRE(load_daemon_config(f.config("hw.toml", "[camera]\nbackend = \"libcamera\"\nexposure_us = 66600\nfps = 15\n[led]\nlink = \"serial\"\n"), c) == "");
    CHECK(check_startup(c) == f.dir + "/hw.toml: camera.exposure_us: 66600 us does not fit the 66667 us frame period at "
                                      "camera.fps (at most the period - 100 us)");
    REQUIRE(load_daemon_config(f.config("hw2.toml", "[camera]\nbackend = \"libcamera\"\nexposure_us = 5000\n[led]\nlink = \"serial\"\n"), c) == "");
    CHECK(check_startup(c) == "");
    // A calibration file for another number of LEDs.
    spit(f.dir + "/calibration.toml", dtest::slurp(RFCAM_SOURCE_DIR "/config/calibration-sample.toml"));
    std::string rig3 = "[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 120\nhue_deg = 120\n[[led]]\nangle_deg = 240\nhue_deg = 240\n";
    spit(f.dir + "/rig3.toml", rig3);
    spit(f.dir + "/cal.toml", "[rig]\nfile = \"rig3.toml\"\n[calibration]\nfile = \"calibration.toml\"\n");
    REQUIRE(load_daemon_config(f.dir + "/cal.toml", c) == "");
    CHECK(check_startup(c) == f.dir + "/cal.toml: calibration.file: " + f.dir + "/calibration.toml: 8 LEDs, the rig has 3");
}

TEST_CASE("config: nan and inf are refused with the file and key") {
    for (const char* v : {"nan", "+nan", "-nan", "inf", "-inf"}) {
        CAPTURE(v);
        CHECK(parse(std::string("[camera]\nfps = ") + v + "\n").find("t.toml: camera.fps: must be in [0.1, 120] (got ") == 0);
        CHECK(parse(std::string("[camera]\nanalogue_gain = ") + v + "\n").find("t.toml: camera.analogue_gain: must be in") == 0);
        CHECK(parse(std::string("[pairing]\nmax_gap_frames = ") + v + "\n").find("t.toml: pairing.max_gap_frames: must be in") == 0);
        CHECK(parse(std::string("[camera]\nwidth = ") + v + "\n") == "t.toml: camera.width: must be an integer");
        CHECK(parse(std::string("[virtual_rig.faults]\nmcu_reset_at = [") + v + "]\n")
                  .find("t.toml: virtual_rig.faults.mcu_reset_at: element 0 must be an integer") == 0);
        rfcam::RigFile rig;
        CHECK(rfcam::parse_rig_toml(std::string("[[led]]\nangle_deg = ") + v + "\nhue_deg = 0\n[[led]]\nangle_deg = 180\nhue_deg = 180\n",
                                    "r.toml", rig)
                  .find("r.toml: led[0].angle_deg: must be a finite number") == 0);
    }
}

TEST_CASE("every TOML file is read only up to kMaxTomlFileBytes: more is one line naming the file, read no further") {
    rfcam::test::TempDir d;
    // Valid TOML all through (a comment), one byte over the limit.
    const std::string big = d / "big.toml";
    {
        std::ofstream f(big, std::ios::binary);
        f << '#' << std::string(rfcam::kMaxTomlFileBytes, 'x');
    }
    const std::string over = ": more than " + std::to_string(rfcam::kMaxTomlFileBytes) + " bytes, the most ";
    auto one_line = [&](const std::string& err, const std::string& path, const std::string& what) {
        CHECK(err == path + over + what + " may have");
        CHECK(err.find('\n') == std::string::npos);
    };
    DaemonConfig c;
    one_line(load_daemon_config(big, c), big, "a configuration file");
    rfcam::RigFile rig;
    one_line(rfcam::load_rig_file(big, rig), big, "a rig file");
    rfcam::calib::CalibrationData cal;
    one_line(rfcam::calib::load_calibration_file(big, cal), big, "a calibration file");
    rfcam::sim::SimConfig sim;
    one_line(rfcam::sim::load_config_file(big, sim), big, "a scene file");
    const std::string replay = d / "replay";
    std::filesystem::create_directories(replay);
    std::filesystem::copy_file(big, replay + "/manifest.toml");
    std::string err;
    CHECK(rfcam::camera::ReplayCamera::open(replay, err) == nullptr);
    one_line(err, replay + "/manifest.toml", "a replay manifest");
    // A device that never ends is refused after the limit, not read forever.
    one_line(load_daemon_config("/dev/zero", c), "/dev/zero", "a configuration file");
    // At the limit it is read (and then judged as TOML: a bare comment has no [camera] etc.).
    const std::string at = d / "at.toml";
    {
        std::ofstream f(at, std::ios::binary);
        f << "# " << std::string(rfcam::kMaxTomlFileBytes - 2, 'x');
    }
    CHECK(rfcam::load_rig_file(at, rig).find(over) == std::string::npos);
}
