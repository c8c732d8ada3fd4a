// SPDX-License-Identifier: MIT
// One RGB LED as the camera sees it: the fitted response and the bounded duty solve.
//
// Model (docs/calibration.md): sub-LED k lights only above a dead zone t_k
// (turn-on delay of the PWM pulse), then linearly:
//     observed_rgb = A * max(0, duty - t)        (ambient subtracted)
// i.e. observed = A * duty + b with b = -A * t while every sub-LED is on.
// A's column k is sub-LED k's color as the camera sees it (cross-talk off
// the diagonal). Units: fraction of full scale at the calibration exposure.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace rfcam::calib {

using Vec3d = std::array<double, 3>;
using Mat3d = std::array<Vec3d, 3>; // [row = camera channel][column = sub-LED]

/// One sweep sample: sub-LED `channel` alone at `duty`, mean color minus ambient.
struct Sample {
    int channel = 0;
    double duty = 0.0;
    Vec3d rgb{};
};

struct LedModel {
    Mat3d a{};          // camera channel c's response to sub-LED k, per unit duty
    Vec3d dead_zone{};  // t_k in duty units, >= 0
    /// RMS of (measured - model) over every sample and channel, relative to
    /// the mean diagonal response at full duty: 0.01 is a 1% fit.
    double residual = 0.0;

    [[nodiscard]] Vec3d offset() const; // b = -A t
    [[nodiscard]] Vec3d predict(const Vec3d& duty) const;
};

/// Fits A and the dead zones to one LED's samples (each channel at >= 2
/// duties above its dead zone). Returns empty on success.
std::string fit_led(const std::vector<Sample>& samples, LedModel& out);

/// min |M x - y|^2 subject to lo <= x <= hi, for 3 variables: exact, by
/// trying every active set (each variable free or at either bound).
Vec3d box_least_squares(const std::vector<Vec3d>& rows, const std::vector<double>& rhs, const Vec3d& lo,
                        const Vec3d& hi);

/// Duties (in [0, max_duty], 0 for a sub-LED left off) that light the LED at
/// `hue_deg` with HSV value `value` and saturation `saturation` (< 0: as
/// saturated as it can). The hue is a heavily weighted row of the
/// least-squares problem (exact HSV hue within its sextant), the value next,
/// the saturation last when none is asked.
Vec3d solve_duty(const LedModel& model, double hue_deg, double value, double max_duty, double saturation = -1.0);

/// HSV of a linear color (OpenCV's definition, as the pipeline uses).
struct HueSat {
    double hue_deg = 0.0, saturation = 0.0, value = 0.0;
};
HueSat hue_sat(const Vec3d& rgb);

} // namespace rfcam::calib
