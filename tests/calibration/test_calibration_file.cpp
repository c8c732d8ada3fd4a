// SPDX-License-Identifier: MIT
// Calibration file: TOML round trip, key errors, atomic write with .prev, the MCU table and its upload.
#include "atomic_file.hpp"
#include "calibration.hpp"
#include "calibration_file.hpp"
#include "read_file.hpp"
#include "virtual_calibration_rig.hpp"

#include <mcu_link.hpp>
#include <sim_transport.hpp>

#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <unistd.h>

using namespace rfcam;
using namespace rfcam::calib;

namespace {

const CalibrationData& ideal_calibration() {
    static CalibrationData data = [] {
        VirtualCalibrationRig rig;
        REQUIRE(rig.setup(sim::RingModel::regular(8)).empty());
        CalibrationResult res;
        REQUIRE(run_calibration(rig, {}, nullptr, res).empty());
        return res.data;
    }();
    return data;
}

std::string temp_dir() {
    auto d = std::filesystem::temp_directory_path() / ("rfcam-calib-test-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d.string();
}

std::string replace_once(std::string s, const std::string& from, const std::string& to) {
    const auto p = s.find(from);
    REQUIRE(p != std::string::npos);
    return s.replace(p, from.size(), to);
}

} // namespace

TEST_CASE("calibration TOML round-trips exactly") {
    const CalibrationData& d = ideal_calibration();
    CalibrationData back;
    REQUIRE(parse_calibration_toml(to_toml(d), "mem", back) == "");
    REQUIRE(back.leds.size() == d.leds.size());
    CHECK(back.value == d.value);
    CHECK(back.saturation == d.saturation);
    CHECK(back.exposure_ms == d.exposure_ms);
    CHECK(back.roi == d.roi);
    CHECK(back.source == d.source);
    for (std::size_t i = 0; i < d.leds.size(); ++i) {
        CHECK(back.leds[i].h_duty == d.leds[i].h_duty);
        CHECK(back.leds[i].hbar_duty == d.leds[i].hbar_duty);
        CHECK(back.leds[i].model.a == d.leds[i].model.a);
        CHECK(back.leds[i].model.dead_zone == d.leds[i].model.dead_zone);
        CHECK(back.leds[i].h_hue_deg == d.leds[i].h_hue_deg);
    }
    CHECK(back.tone_curve == "srgb");
    REQUIRE_FALSE(d.noise.empty()); // measured on the white target
    CHECK(back.noise.level == d.noise.level);
    CHECK(back.noise.sigma == d.noise.sigma);
    CHECK(back.noise.analog_gain == d.noise.analog_gain);
    CHECK(to_toml(back) == to_toml(d));
}

namespace {
/// The calibration text without its [noise] table (it is the last).
std::string without_noise(const std::string& text) {
    const auto p = text.find("\n# The camera's temporal noise");
    REQUIRE(p != std::string::npos);
    return text.substr(0, p + 1);
}
} // namespace

TEST_CASE("calibration [noise]: one sigma for all channels, and a file without [noise] falls back") {
    const std::string base = without_noise(to_toml(ideal_calibration()));
    CalibrationData d;
    REQUIRE(parse_calibration_toml(base + "[noise]\nanalog_gain = 2.0\nlevel = [16, 64.5, 200]\nsigma = [2.5, 1.5, 1.25]\n",
                                   "cal.toml", d) == "");
    CHECK(d.noise.level == std::vector<float>{16.0f, 64.5f, 200.0f});
    for (const auto& s : d.noise.sigma) CHECK(s == std::vector<float>{2.5f, 1.5f, 1.25f});
    CHECK(d.noise.analog_gain == 2.0);
    CHECK(to_toml(d).find("sigma = [2.5, 1.5, 1.25]") != std::string::npos); // written back alike
    std::string warning;
    CHECK(calibration_noise(d, "cal.toml", NoiseCurve{}, warning).level == d.noise.level);
    CHECK(warning.empty());

    CalibrationData old;
    REQUIRE(parse_calibration_toml(base, "cal.toml", old) == ""); // a calibration from before the noise measurement
    CHECK(old.noise.empty());
    NoiseCurve rig_curve;
    rig_curve.level = {10.0f, 100.0f};
    for (auto& s : rig_curve.sigma) s = {3.0f, 2.0f};
    CHECK(calibration_noise(old, "cal.toml", rig_curve, warning).level == rig_curve.level);
    CHECK(warning.find("cal.toml has no [noise]") == 0);
    CHECK(warning.find("rig file") != std::string::npos);
    CHECK(calibration_noise(old, "cal.toml", NoiseCurve{}, warning).level == NoiseCurve::default_sensor().level);
    CHECK(warning.find("default sensor") != std::string::npos);
    CHECK(warning.find('\n') == std::string::npos);
}

TEST_CASE("calibration [noise] errors are one line naming the file and the key") {
    const std::string base = without_noise(to_toml(ideal_calibration()));
    struct Case {
        std::string noise, expect;
    } cases[] = {
        {"[noise]\nlevel = [16, 32]\nsigma = [1.5, -1]\n", "noise.sigma: noise curve: sigma -1"},
        {"[noise]\nlevel = [32, 16]\nsigma = [1.5, 1.4]\n", "noise.level: noise curve: levels must strictly increase"},
        {"[noise]\nlevel = [16, 16]\nsigma = [1.5, 1.4]\n", "noise.level: noise curve: levels must strictly increase"},
        {"[noise]\nlevel = [16, 300]\nsigma = [1.5, 1.4]\n", "noise.level: noise curve: level 300"},
        {"[noise]\nlevel = []\nsigma = []\n", "noise.level: noise curve has no levels"},
        {"[noise]\nlevel = [16, 32]\nsigma_r = [1, 1]\nsigma_g = [1]\nsigma_b = [1, 1]\n", "noise.sigma_g: noise curve: 2 levels but 1"},
        {"[noise]\nlevel = [16, 32]\nsigma_r = [1, 1]\nsigma_b = [1, 1]\n", "missing key 'noise.sigma_g'"},
        {"[noise]\nlevel = [16, 32]\nsigma = [nan, 1]\n", "noise.sigma[0]: must be a finite number"},
        {"[noise]\nlevel = [16, \"x\"]\nsigma = [1, 1]\n", "noise.level[1]: expected a number"},
        {"[noise]\nsigma = [1, 1]\n", "missing key 'noise.level'"},
        {"[noise]\nlevel = [16]\n", "missing key 'noise.sigma'"},
        {"[noise]\nlevel = [16]\nsigma = [1]\nsigma_r = [1]\n", "noise.sigma: give either sigma"},
        {"[noise]\nlevel = [16]\nsigmas = [1]\n", "unknown key 'noise.sigmas' (did you mean 'noise.sigma'?)"},
        {"[noise]\nlevel = [16]\nsigma = [1]\nanalog_gain = 0\n", "noise.analog_gain: 0.0 is out of range"},
        {"[noise]\nlevel = 16\nsigma = [1]\n", "noise.level: expected an array of numbers"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.noise);
        CalibrationData out;
        const std::string e = parse_calibration_toml(base + c.noise, "cal.toml", out);
        CAPTURE(e);
        CHECK(e.rfind("cal.toml: ", 0) == 0);
        CHECK(e.find(c.expect) != std::string::npos);
        CHECK(e.find('\n') == std::string::npos);
    }
    CalibrationData out;
    CHECK(parse_calibration_toml("noise = 3\n" + base, "cal.toml", out).find("cal.toml: noise: expected a table") == 0);
}

TEST_CASE("calibration TOML errors name the key") {
    const std::string good = to_toml(ideal_calibration());
    CalibrationData out;
    std::string e = parse_calibration_toml(replace_once(good, "hbar_duty =", "hbar_dutty ="), "cal.toml", out);
    CHECK(e.find("cal.toml: unknown key 'led[0].hbar_dutty' (did you mean 'led[0].hbar_duty'?)") == 0);
    e = parse_calibration_toml(replace_once(good, "\nvalue =", "\nvalu ="), "cal.toml", out);
    CHECK(e.find("unknown key 'calibration.valu' (did you mean 'calibration.value'?)") != std::string::npos);
    e = parse_calibration_toml(replace_once(good, "format = 1", "format = 2"), "cal.toml", out);
    CHECK(e.find("calibration.format: format 2 is not supported") != std::string::npos);
    e = parse_calibration_toml(replace_once(good, "h_duty = [", "h_duty = [0.5, "), "cal.toml", out);
    CHECK(e.find("led[0].h_duty: expected 3 numbers") != std::string::npos);
    e = parse_calibration_toml(replace_once(good, "index = 1", "index = 5"), "cal.toml", out);
    CHECK(e.find("led[1].index: expected 1") != std::string::npos);
    e = parse_calibration_toml("[calibration]\nformat = 1\n", "cal.toml", out);
    CHECK(e.find("missing key 'calibration.exposure_ms'") != std::string::npos);
    e = parse_calibration_toml("this is = = not toml", "cal.toml", out);
    CHECK(e.find("cal.toml") == 0);
}

TEST_CASE("the calibration file is replaced atomically and the previous one kept") {
    const std::string dir = temp_dir(), path = dir + "/calibration.toml";
    CalibrationData a = ideal_calibration(), b = a;
    b.source = "second";
    REQUIRE(save_calibration_file(path, a) == "");
    CHECK_FALSE(std::filesystem::exists(path + ".prev"));
    REQUIRE(save_calibration_file(path, b) == "");
    CalibrationData now, prev;
    REQUIRE(load_calibration_file(path, now) == "");
    REQUIRE(load_calibration_file(path + ".prev", prev) == "");
    CHECK(now.source == "second");
    CHECK(prev.source == a.source);
    for (const auto& entry : std::filesystem::directory_iterator(dir))
        CHECK(entry.path().string().find(".tmp.") == std::string::npos); // no temp left behind
    CHECK(write_file_atomic(dir + "/no/such/dir/x.toml", "x").find("cannot create") != std::string::npos);
    std::filesystem::remove_all(dir);
}

TEST_CASE("keeping the previous file reads nothing of it - read_file refuses more than a TOML file may hold") {
    const std::string dir = temp_dir(), path = dir + "/rfcamd.toml";
    const std::string big(kMaxTomlFileBytes + 4096, 'x'); // no file rfcam would load, still kept
    {
        std::ofstream(path, std::ios::binary) << big;
    }
    REQUIRE(write_file_atomic(path, "[daemon]\n", true) == "");
    CHECK(std::filesystem::file_size(path + ".prev") == big.size());
    std::string text;
    REQUIRE(read_file(path, text) == "");
    CHECK(text == "[daemon]\n");
    const std::string e = read_file(path + ".prev", text);
    CHECK(e.find(path + ".prev: more than " + std::to_string(kMaxTomlFileBytes) + " bytes") == 0);
    CHECK(read_file(dir + "/missing.toml", text).find("cannot open") != std::string::npos);
    // Writing again keeps the small file as .prev: the big one is gone, nothing else left behind.
    REQUIRE(write_file_atomic(path, "[daemon]\nport = 7070\n", true) == "");
    REQUIRE(read_file(path + ".prev", text) == "");
    CHECK(text == "[daemon]\n");
    int files = 0;
    for (const auto& entry : std::filesystem::directory_iterator(dir)) {
        ++files;
        CHECK(entry.path().string().find(".tmp.") == std::string::npos);
    }
    CHECK(files == 2);
    std::filesystem::remove_all(dir);
}

TEST_CASE("the MCU duty table: 12-bit, channel 3*LED + sub-LED, H in slot 0, limits checked") {
    const CalibrationData& d = ideal_calibration();
    McuDutyTable t{};
    REQUIRE(mcu_duty_table(d, t) == "");
    for (std::size_t i = 0; i < 8; ++i)
        for (std::size_t k = 0; k < 3; ++k) {
            CHECK(t[0][3 * i + k] == to_mcu_duty(d.leds[i].h_duty[k]));
            CHECK(t[1][3 * i + k] == to_mcu_duty(d.leds[i].hbar_duty[k]));
        }
    CHECK(to_mcu_duty(1.0) == 4095);
    CHECK(to_mcu_duty(0.5) == 2048);
    CHECK(to_mcu_duty(-1.0) == 0);
    CHECK(mcu_duty_table(d, t, 100).find("exceeds the MCU channel limit 100") != std::string::npos);
    CHECK(mcu_duty_table(d, t, 4095, 1000).find("exceeds the MCU total limit") != std::string::npos);
    CalibrationData three = d;
    three.leds.resize(3);
    CHECK(mcu_duty_table(three, t).find("8 LEDs") != std::string::npos);

    // Uploaded through the host link to the simulated MCU: both slots accepted.
    mcu::SimMcu sim;
    mculink::McuLink link(std::make_unique<mculink::SimTransport>(sim));
    REQUIRE(link.identify() == 0);
    REQUIRE(mcu_duty_table(d, t) == "");
    CHECK(link.set_pattern(0, t[0]) == 0);
    CHECK(link.set_pattern(1, t[1]) == 0);
    mculink::Status st;
    REQUIRE(link.get_status(&st) == 0);
    CHECK(st.patterns_valid == 0x3);
}

TEST_CASE("config/calibration-sample.toml parses and matches the ideal virtual rig") {
    // RFCAM_REGENERATE_SAMPLES=1 rewrites the sample from the ideal virtual rig.
    if (std::getenv("RFCAM_REGENERATE_SAMPLES"))
        REQUIRE(write_file_atomic(RFCAM_SOURCE_DIR "/config/calibration-sample.toml", to_toml(ideal_calibration()), false) == "");
    CalibrationData sample;
    REQUIRE(load_calibration_file(RFCAM_SOURCE_DIR "/config/calibration-sample.toml", sample) == "");
    const CalibrationData& d = ideal_calibration();
    REQUIRE(sample.leds.size() == d.leds.size());
    for (std::size_t i = 0; i < d.leds.size(); ++i)
        for (std::size_t k = 0; k < 3; ++k) CHECK(sample.leds[i].h_duty[k] == doctest::Approx(d.leds[i].h_duty[k]).epsilon(0.02).scale(1.0));
    McuDutyTable t{};
    CHECK(mcu_duty_table(sample, t) == "");
}

namespace {
/// `text` without the first line that starts with `key =`.
std::string drop_line(std::string text, const std::string& key) {
    const auto p = text.find("\n" + key + " =");
    REQUIRE(p != std::string::npos);
    return text.erase(p, text.find('\n', p + 1) - p);
}
} // namespace

TEST_CASE("calibration: h_saturation without hbar_* is refused at load, so every loaded file round-trips") {
    const std::string good = to_toml(ideal_calibration());
    CalibrationData out;
    // Part of the measured group: refused with the key that is missing, not written back as -1.
    std::string part = drop_line(drop_line(good, "hbar_hue_deg"), "hbar_saturation");
    std::string e = parse_calibration_toml(part, "cal.toml", out);
    CHECK(e.find("cal.toml: missing key 'led[0].hbar_hue_deg': led[0].h_hue_deg, led[0].h_saturation given without "
                 "led[0].hbar_hue_deg, led[0].hbar_saturation") == 0);
    CHECK(e.find('\n') == std::string::npos);
    e = parse_calibration_toml(drop_line(good, "h_hue_deg"), "cal.toml", out);
    CHECK(e.find("cal.toml: missing key 'led[0].h_hue_deg'") == 0);
    // None of the group: loads, and what is written parses again to the same text.
    std::string none = drop_line(drop_line(part, "h_hue_deg"), "h_saturation");
    REQUIRE(parse_calibration_toml(none, "cal.toml", out) == "");
    CHECK(out.leds[0].h_saturation < 0.0);
    const std::string written = to_toml(out);
    CHECK(written.find("hbar_saturation = -1") == std::string::npos);
    CalibrationData again;
    REQUIRE(parse_calibration_toml(written, "cal.toml", again) == "");
    CHECK(to_toml(again) == written);
    // The whole group round-trips too.
    REQUIRE(parse_calibration_toml(good, "cal.toml", out) == "");
    CHECK(to_toml(out) == good);
}

TEST_CASE("calibration: nan and inf are refused with the key") {
    const std::string good = to_toml(ideal_calibration());
    CalibrationData out;
    for (const char* bad : {"nan", "inf", "-inf"}) {
        CAPTURE(bad);
        std::string e = parse_calibration_toml(replace_once(good, "\nvalue = ", std::string("\nvalue = ") + bad + " #"), "cal.toml", out);
        CHECK(e.find("cal.toml: calibration.value: ") == 0);
        e = parse_calibration_toml(replace_once(good, "h_duty = [", std::string("h_duty = [") + bad + ", "), "cal.toml", out);
        CHECK(e.find("cal.toml: led[0].h_duty") == 0);
    }
}

TEST_CASE("calibration: what the fuzz target found (tests/fuzz/corpus/calibration/crash-*) stays fixed") {
    const std::string good = to_toml(ideal_calibration());
    CalibrationData out;
    // a and dead_zone at their limits make b = -a * dead_zone = -300: it was written, then refused
    // on reading ("b[0]: -300.0 is out of range [-100, 100]"), so the file did not read back.
    {
        CalibrationData d = ideal_calibration();
        for (auto& row : d.leds[0].model.a) row = {100.0, 100.0, 100.0};
        d.leds[0].model.dead_zone = {1.0, 1.0, 1.0};
        d.leds[0].h_duty = d.leds[0].hbar_duty = {1.0, 1.0, 1.0};
        const std::string written = to_toml(d);
        CHECK(written.find("b = [-300.0, -300.0, -300.0]") != std::string::npos);
        REQUIRE(parse_calibration_toml(written, "cal.toml", out) == "");
        CHECK(out.leds[0].model.a == d.leds[0].model.a);
        CHECK(to_toml(out) == written);
    }
    // A control character in a string (here a tab, escaped) was read, then dropped by the
    // writer: the file read back as another value. It is refused on reading.
    std::string e = parse_calibration_toml(replace_once(good, "\nsource = \"", "\nsource = \"a\\tb"), "cal.toml", out);
    CHECK(e.find("cal.toml: calibration.source: control characters are not allowed (line ") == 0);
    e = parse_calibration_toml(replace_once(good, "\nsource = \"", "\nsource = \"\\u007f"), "cal.toml", out);
    CHECK(e.find("cal.toml: calibration.source: control characters are not allowed") == 0);
    // A key holding a line end was quoted as is: a two-line error. Now escaped.
    e = parse_calibration_toml(replace_once(good, "[calibration]\n", "[calibration]\n\"bad\\nkey\" = 1\n"), "cal.toml", out);
    CHECK(e.find("cal.toml: unknown key 'calibration.bad\\x0akey'") == 0);
    CHECK(e.find('\n') == std::string::npos);
}
