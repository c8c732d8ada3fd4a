// SPDX-License-Identifier: MIT
// The sensor's temporal noise as the extractor sees it: a photon transfer
// curve in the code values of the delivered 8-bit stream, and the quadratic
// variance model the noise-aware two-shot extractor evaluates per pixel.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace rfcam {

/// Per channel (R, G, B), the standard deviation of a pixel's 8-bit code
/// value between frames at each mean code level (EMVA 1288's temporal
/// noise, after the camera's tone curve): what the calibration routine
/// measures on its white-target frames and what a rig file may carry.
/// Levels strictly increase within 0..255; sigmas are positive.
struct NoiseCurve {
    std::vector<float> level;
    std::array<std::vector<float>, 3> sigma;
    /// The analog gain the curve was taken at (informational).
    double analog_gain = 1.0;

    [[nodiscard]] bool empty() const { return level.empty(); }
    /// Empty when usable; otherwise what is wrong (one line).
    [[nodiscard]] std::string validate() const;
    /// Sigma of channel c at a code level, interpolated linearly between
    /// samples and held constant beyond the first and last.
    [[nodiscard]] float sigma_at(int channel, float level) const;

    /// The virtual rig's default sensor (an IMX296-class global-shutter
    /// sensor at analog gain 1 behind an sRGB tone curve,
    /// docs/virtual-rig.md): the fallback when no rig or calibration file
    /// gives a curve.
    static NoiseCurve default_sensor();
};

/// Variance of a code value at mean level v, per channel:
///   var_c(v) = c0[c] + c1[c] v + c2[c] v^2   (code values squared),
/// fitted to a NoiseCurve. Floored at `floor` (the 8-bit quantization
/// variance, 1/12) wherever the fit dips below it.
struct NoiseModel {
    std::array<float, 3> c0{1.0f, 1.0f, 1.0f};
    std::array<float, 3> c1{0.0f, 0.0f, 0.0f};
    std::array<float, 3> c2{0.0f, 0.0f, 0.0f};
    float floor = 1.0f / 12.0f;

    /// Least-squares fit of sigma^2 (weighted by 1/sigma^4, so relative
    /// errors count) over the curve's levels; a curve of one or two levels
    /// gives a constant or a line.
    static NoiseModel fit(const NoiseCurve& curve);
    [[nodiscard]] float variance(int channel, float level) const;
    /// Largest |fitted sigma / curve sigma - 1| over the curve's samples.
    [[nodiscard]] double max_relative_error(const NoiseCurve& curve) const;
};

} // namespace rfcam
