// SPDX-License-Identifier: MIT
// The calibration file: per-LED fitted response and the duties of H and H-bar, TOML, and the MCU table.
#pragma once

#include "response_model.hpp"

#include "rfcam/pipeline/noise.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::calib {

/// What one LED's calibration found (docs/calibration.md, "File format").
struct LedCalibration {
    double angle_deg = 0.0;
    double hue_deg = 0.0;  // target hue in M1 (H); H-bar is hue_deg + 180
    LedModel model;        // fitted response (A, dead zone, residual)
    Vec3d h_duty{};        // duties (R, G, B) in [0, 1] for pattern H
    Vec3d hbar_duty{};     // ... and for H-bar
    /// Measured in the final capture of this LED alone (ambient subtracted);
    /// negative saturation: not verified.
    double h_hue_deg = 0.0, h_saturation = -1.0;
    double hbar_hue_deg = 0.0, hbar_saturation = -1.0;
};

struct CalibrationData {
    static constexpr int kFormat = 1;
    int format = kFormat;
    std::string created_utc;   // ISO 8601, e.g. 2025-01-31T12:00:00Z
    std::string source;        // CalibrationRig::describe()
    std::string method = "per-led"; // "per-led" or "shared" (the paper: one response for all LEDs)
    double exposure_ms = 0.0;  // exposure of the sweeps: A's units are fractions of full scale at it
    double max_duty = 1.0;     // duty ceiling the solve respected
    double value = 0.0;        // common HSV value of every LED (equal brightness), model units
    double saturation = 1.0;   // common HSV saturation of every LED (the least the cross-talk allows)
    std::array<int, 4> roi{};  // x, y, width, height of the measured region (pixels)
    /// The camera tone curve the frames were decoded with (CameraTone::name());
    /// empty: not recorded (optional key).
    std::string tone_curve;
    std::vector<LedCalibration> leds;
    /// The camera's temporal noise measured on the white target ([noise];
    /// docs/calibration.md, "Noise"); empty: the file has none, and the
    /// user falls back (calibration_noise()).
    NoiseCurve noise;
};

/// The noise curve a calibration gives the extractor: its own [noise]; a
/// file without one (written before the noise measurement, or where no
/// level was usable) falls back to `rig_noise` (the rig file's [noise]) when
/// not empty, else NoiseCurve::default_sensor(), and `warning` says so (one
/// line naming `source`, for the log; else cleared).
NoiseCurve calibration_noise(const CalibrationData& data, const std::string& source, const NoiseCurve& rig_noise,
                             std::string& warning);

/// TOML text of a calibration (stable key order, comments saying what the numbers mean).
std::string to_toml(const CalibrationData& data);
/// Parses calibration TOML. Unknown or missing keys and bad values are
/// errors naming the key ("SOURCE: led[2].h_duty: expected 3 numbers (line 40)");
/// a bad [noise] curve too ("SOURCE: noise.level: noise curve: levels must
/// strictly increase (line 90)"). The [noise] table is optional.
std::string parse_calibration_toml(std::string_view text, const std::string& source_name, CalibrationData& out);
std::string load_calibration_file(const std::string& path, CalibrationData& out);
/// Writes atomically (PATH.prev keeps the previous calibration).
std::string save_calibration_file(const std::string& path, const CalibrationData& data);

/// Number of LED channels and the 12-bit scale of the MCU (mcu/protocol/rfc_proto.h).
inline constexpr std::size_t kMcuChannels = 24;
inline constexpr std::uint16_t kMcuDutyMax = 4095;
/// One pattern slot as SET_PATTERN carries it: channel 3*led + sub-LED (R, G, B), 0..4095.
using McuPattern = std::array<std::uint16_t, kMcuChannels>;
/// Slot 0 = H, slot 1 = H-bar: what McuLink::set_pattern(slot, table[slot]) uploads.
using McuDutyTable = std::array<McuPattern, 2>;

/// A duty in [0, 1] as the MCU's 12-bit on-time (round(duty * 4095)).
std::uint16_t to_mcu_duty(double duty);
/// The 2 x 24 table of a calibration. Refuses when the ring does not have 8
/// LEDs or a pattern exceeds the MCU's limits (per channel, and the sum of
/// a pattern: SET_LIMITS; the firmware's defaults are 4095 and 18 * 4095).
std::string mcu_duty_table(const CalibrationData& data, McuDutyTable& out, std::uint16_t channel_duty_max = 4095,
                           std::uint32_t total_duty_max = 18u * 4095u);
/// The N*3 duties of a pattern (slot 0 H, 1 H-bar) for the virtual rig, quantized to
/// the 12 bits the MCU lights.
std::vector<float> pattern_duties(const CalibrationData& data, int slot);

} // namespace rfcam::calib
