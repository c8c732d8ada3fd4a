// SPDX-License-Identifier: MIT
// ConsoleSession against the in-process backend: every command, errors, prompts, calibration in the background.
#include "console_session.hpp"
#include "console_test_util.hpp"

#include <doctest/doctest.h>

#include <mutex>

using namespace rfcam;
using namespace rfcam::console;

namespace {

struct Harness {
    std::string dir = test::temp_dir("session");
    SimConsoleBackend backend{test::backend_options(dir)};
    std::mutex m;
    std::string out;
    ConsoleSession session{backend, [this](std::string_view t) {
                               std::lock_guard lock(m);
                               out.append(t);
                           }};
    Harness() { REQUIRE(backend.init() == ""); }
    ~Harness() { std::filesystem::remove_all(dir); }
    /// Feeds and returns what came out.
    std::string run(std::string_view bytes) {
        {
            std::lock_guard lock(m);
            out.clear();
        }
        session.feed(bytes);
        std::lock_guard lock(m);
        return out;
    }
};

int count(const std::string& s, const std::string& what) {
    int n = 0;
    for (auto p = s.find(what); p != std::string::npos; p = s.find(what, p + what.size())) ++n;
    return n;
}

} // namespace

TEST_CASE("every reply ends with one prompt - errors are one line") {
    Harness h;
    std::string r = h.run("help\r\n");
    CHECK(r.find("calibrate [dry-run]") != std::string::npos);
    CHECK(r.ends_with("\r\nrfcam> "));
    CHECK(count(r, "rfcam> ") == 1);
    r = h.run("frobnicate now\n");
    CHECK(r == "error: unknown command 'frobnicate' ('help' lists the commands)\r\nrfcam> ");
    CHECK(h.run("led 9\n").starts_with("error: led: LED must be 0..7"));
    CHECK(h.run("led 2 x 0.5\n").starts_with("error: led: CHANNEL must be r, g or b"));
    CHECK(h.run("led 2 g 1.5\n").starts_with("error: led: DUTY must be a number in 0..1"));
    CHECK(h.run("led 2 g 0.25\n").starts_with("ok: LED 2 G at duty 0.250"));
    CHECK(h.run("led off\n").starts_with("ok: LED test off"));
    CHECK(h.run("pattern hbar\n").starts_with("ok: pattern HBAR on"));
    CHECK(h.run("pattern sideways\n").starts_with("error: pattern: expected H, HBAR or off"));
    CHECK(h.run("get nope\n").starts_with("error: get: unknown key 'nope'"));
    CHECK(h.run("set camera.fps 1000\n").starts_with("error: set: camera.fps must be a number in"));
    CHECK(h.run("set camera.fps\n").starts_with("error: set: usage: set KEY VALUE"));
    CHECK(h.run("cancel\n").starts_with("error: cancel: no calibration is running"));
    CHECK(h.run("calibrate levels=1\n").starts_with("error: calibrate: levels must be"));
    CHECK(h.run("\n") == "rfcam> ");
    CHECK(h.run("quit\n") == "bye\r\n");
    CHECK(h.session.quit_requested());
}

TEST_CASE("set, get and save persist atomically - capture writes a PNG") {
    Harness h;
    CHECK(h.run("set camera.fps 15\n").starts_with("ok: camera.fps = 15 (not saved"));
    CHECK(h.run("get camera.fps\n").starts_with("camera.fps = 15\r\n"));
    CHECK(h.run("get\n").find("stream.port = 7070") != std::string::npos);
    CHECK(h.run("save\n").starts_with("ok: saved " + h.dir + "/rfcamd.toml"));
    CHECK(h.run("save\n").starts_with("ok: saved"));
    CHECK(std::filesystem::exists(h.dir + "/rfcamd.toml.prev"));
    CHECK(h.run("capture " + h.dir + "/frame.png\n").starts_with("ok: wrote"));
    CHECK(std::filesystem::file_size(h.dir + "/frame.png") > 100);
    CHECK(h.run("capture /no/such/dir/f.png\n").starts_with("error: capture:"));
}

TEST_CASE("calibrate runs in the background, writes the file and uploads the patterns") {
    Harness h;
    CHECK(h.run("calibrate\n").starts_with("ok: calibration started"));
    CHECK(h.run("calibrate\n").find("already running") != std::string::npos);
    h.session.wait_idle();
    std::string all;
    {
        std::lock_guard lock(h.m);
        all = h.out;
    }
    CHECK(all.find("[calibrate] done: worst hue error") != std::string::npos);
    CHECK(std::filesystem::exists(h.dir + "/calibration.toml"));
    CHECK(h.run("status\n").find("calibration: idle; last: done") != std::string::npos);
    mculink::Status st;
    REQUIRE(h.backend.link().get_status(&st) == 0);
    CHECK(st.patterns_valid == 0x3);
    // Cancel: nothing written the second time.
    std::filesystem::remove(h.dir + "/calibration.toml");
    h.run("calibrate naive=off\n");
    h.run("cancel\n");
    h.session.wait_idle();
    CHECK(h.run("status\n").find("cancelled: nothing written") != std::string::npos);
    CHECK_FALSE(std::filesystem::exists(h.dir + "/calibration.toml"));
}

TEST_CASE("help calibrate lists tone= and noise= - the rig reports the virtual rig's tone curve and gain") {
    Harness h;
    const std::string r = h.run("help calibrate\n");
    CHECK(r.find("tone=auto|srgb|linear|gamma|gamma:G") != std::string::npos);
    CHECK(r.find("noise=on|off") != std::string::npos);

    // A dim card: auto exposure runs out of exposure and raises the gain, so
    // a rig that did not forward analog_gain() would read the default 1.0.
    const std::string dir = test::temp_dir("session-gain");
    SimConsoleBackend::Options o = test::backend_options(dir);
    o.target.albedo = 0.002f;
    SimConsoleBackend backend(o);
    REQUIRE(backend.init() == "");
    calib::VirtualCalibrationRig direct;
    REQUIRE(direct.setup(o.ring, o.target) == "");
    REQUIRE(direct.analog_gain() > 1.0);
    calib::CalibrationRig* rig = nullptr;
    REQUIRE(backend.acquire_calibration_rig(rig) == "");
    REQUIRE(rig != nullptr);
    CHECK(rig->analog_gain() == doctest::Approx(direct.analog_gain()));
    CHECK(rig->tone_curve().name() == direct.tone_curve().name());
    CHECK(rig->tone_curve().black_level_dn == direct.tone_curve().black_level_dn);
    backend.release_calibration_rig();
    std::filesystem::remove_all(dir);
}
