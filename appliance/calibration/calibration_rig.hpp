// SPDX-License-Identifier: MIT
// What the calibration routine drives: flash given duty cycles, return the frame.
//
// rfcamd implements this over its own camera and MCU link, holding the
// stream (StreamCalibrationRig); VirtualCalibrationRig renders the virtual
// rig's ring in front of a white card directly, for tests of the routine.
// The routine calls it from its own thread, one frame at a time.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/rig.hpp"
#include "rfcam/rig/renderer.hpp"

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::calib {

/// How the camera's ISP turns linear light into its 8-bit output codes. The
/// LED response fit works on linear values, so every frame is decoded
/// through this first (docs/calibration.md, "Tone curve").
struct CameraTone {
    sim::ToneCurve curve = sim::ToneCurve::Srgb; // libcamera's RGB streams are sRGB-encoded
    double gamma = 2.2;                          // ToneCurve::Gamma's exponent
    double black_level_dn = 0.0;                 // pedestal left in the codes

    /// The linear signal (fraction of full scale) of an output code.
    [[nodiscard]] double decode(double code) const;
    /// decode() of every code 0..255.
    [[nodiscard]] std::array<double, 256> decode_table() const;
    /// "srgb", "linear", "gamma:2.2" (what parse() reads back).
    [[nodiscard]] std::string name() const;
    /// Reads "srgb", "linear", "gamma" (2.2) or "gamma:G" (G in 0.1..10).
    static bool parse(std::string_view text, CameraTone& out);
};

class CalibrationRig {
public:
    virtual ~CalibrationRig() = default;

    /// The ring: LED angles and M1 hues, in ring order (the table's LED order).
    [[nodiscard]] virtual Rig rig() const = 0;
    /// The exposure a normal frame uses; the routine exposes relative to it.
    [[nodiscard]] virtual double nominal_exposure_ms() const = 0;
    /// Lights `duty` (N*3 values in [0, 1], (R, G, B) per LED in LED order)
    /// for one frame of `exposure_ms` (the flash spanning the exposure) and
    /// returns it. Returns empty on success, else what failed.
    virtual std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) = 0;
    /// One line for the calibration file's metadata ("virtual rig ...", a serial number).
    [[nodiscard]] virtual std::string describe() const = 0;
    /// The camera's tone curve (CalibrationOptions::tone overrides it). The
    /// default, sRGB, is what a libcamera RGB stream delivers.
    [[nodiscard]] virtual CameraTone tone_curve() const { return {}; }
    /// The analog gain the frames are taken at (recorded with the noise
    /// curve the routine measures; informational).
    [[nodiscard]] virtual double analog_gain() const { return 1.0; }
};

} // namespace rfcam::calib
