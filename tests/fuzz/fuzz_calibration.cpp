// SPDX-License-Identifier: MIT
// The calibration file reader and writer: any text either gets one printable
// line of error starting with the file's name, or a calibration that, written
// back (to_toml), parses to the same value, every field exactly, the noise
// curve and the measured hue and saturation of H and H-bar (all four or none)
// included; its written form is then stable. The MCU table of an accepted
// file is built or refused in one line.
#include "calibration_file.hpp"
#include "fuzz_check.hpp"

#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

using rfcam::calib::CalibrationData;
using rfcam::calib::LedCalibration;

namespace {

bool same_led(const LedCalibration& a, const LedCalibration& b) {
    return a.angle_deg == b.angle_deg && a.hue_deg == b.hue_deg && a.model.a == b.model.a &&
           a.model.dead_zone == b.model.dead_zone && a.model.residual == b.model.residual && a.h_duty == b.h_duty &&
           a.hbar_duty == b.hbar_duty && a.h_hue_deg == b.h_hue_deg && a.h_saturation == b.h_saturation &&
           a.hbar_hue_deg == b.hbar_hue_deg && a.hbar_saturation == b.hbar_saturation;
}

bool same(const CalibrationData& a, const CalibrationData& b) {
    if (a.leds.size() != b.leds.size()) return false;
    for (std::size_t i = 0; i < a.leds.size(); ++i)
        if (!same_led(a.leds[i], b.leds[i])) return false;
    return a.format == b.format && a.created_utc == b.created_utc && a.source == b.source && a.method == b.method &&
           a.exposure_ms == b.exposure_ms && a.max_duty == b.max_duty && a.value == b.value &&
           a.saturation == b.saturation && a.roi == b.roi && a.tone_curve == b.tone_curve &&
           a.noise.analog_gain == b.noise.analog_gain && a.noise.level == b.noise.level && a.noise.sigma == b.noise.sigma;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    CalibrationData a;
    const std::string err = rfcam::calib::parse_calibration_toml(text, "fuzz.toml", a);
    if (!err.empty()) {
        FUZZ_CHECK_ERROR_LINE(err, "fuzz.toml");
        return 0;
    }
    FUZZ_CHECK(!a.leds.empty());
    for (const LedCalibration& l : a.leds) {
        const bool measured = l.h_saturation >= 0.0;
        FUZZ_CHECK(measured == (l.hbar_saturation >= 0.0)); // both or none
    }
    const std::string once = rfcam::calib::to_toml(a);
    CalibrationData b;
    const std::string err2 = rfcam::calib::parse_calibration_toml(once, "written.toml", b);
    if (!err2.empty()) std::fprintf(stderr, "written back:\n%s\nrejected: %s\n", once.c_str(), err2.c_str());
    FUZZ_CHECK(err2.empty());
    FUZZ_CHECK(same(a, b));
    FUZZ_CHECK(rfcam::calib::to_toml(b) == once);
    // What the daemon does with it at start.
    rfcam::calib::McuDutyTable table{};
    const std::string table_err = rfcam::calib::mcu_duty_table(a, table);
    FUZZ_CHECK(table_err.empty() ? a.leds.size() == 8 : one_printable_line(table_err));
    FUZZ_CHECK(rfcam::calib::pattern_duties(a, 0).size() == a.leds.size() * 3);
    std::string warning;
    FUZZ_CHECK(!rfcam::calib::calibration_noise(a, "fuzz.toml", {}, warning).empty());
    FUZZ_CHECK(a.noise.empty() ? one_printable_line(warning) : warning.empty());
    return 0;
}
