// SPDX-License-Identifier: MIT
// The sensor's temporal noise as the extractor sees it: a photon transfer
// curve in the code values of the delivered 8-bit stream, and the quadratic
// variance model the noise-aware two-shot extractor evaluates per pixel.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <array>
#include <string>
#include <vector>

namespace rfcam {

/// The extractor's 3x3 pooling of the light's chroma, whose scale a
/// NoiseCurve is measured at: weights kPoolTaps[i] kPoolTaps[j] / kPoolSum,
/// (1 2 1) x (1 2 1) / 16. The calibration, the estimate and the virtual
/// rig's true curve all take their factors from here.
inline constexpr int kPoolTaps[3] = {1, 2, 1};
inline constexpr int kPoolSum = (kPoolTaps[0] + kPoolTaps[1] + kPoolTaps[2]) * (kPoolTaps[0] + kPoolTaps[1] + kPoolTaps[2]);
/// The pooling's variance gain for independent pixels, the sum of its
/// squared weights (36 / 256).
inline constexpr double kPoolGain2 =
    static_cast<double>((kPoolTaps[0] * kPoolTaps[0] + kPoolTaps[1] * kPoolTaps[1] + kPoolTaps[2] * kPoolTaps[2]) *
                        (kPoolTaps[0] * kPoolTaps[0] + kPoolTaps[1] * kPoolTaps[1] + kPoolTaps[2] * kPoolTaps[2])) /
    (static_cast<double>(kPoolSum) * kPoolSum);

/// How the noise of the extractor's other two estimates relates to a
/// NoiseCurve, per channel (R, G, B): the variance of each estimate of the
/// light's chroma over what independent pixels at the curve's sigma would
/// give it. 1 for noise independent between pixels. A demosaic correlates
/// neighbours, so the 3x3 pooling's variance (the curve's scale) grows while
/// a pixel's own shrinks, and estimates that weigh few pixels (the sharp
/// pooling's centre, a three-pixel line) see less noise than the curve
/// implies: bilinear RGGB gives 0.44 (R, B) and 0.58 (G) for the sharp
/// pooling, 0.53 and 0.69 for a line along a row or a column, 0.43 and 0.50
/// for a diagonal one (SensorModel::noise_curve()).
///   sharp: the sharp pooling, weights (1 2 1; 2 24 2; 1 2 1) / 36;
///   line: the sum of three pixels along a row or a column;
///   diagonal: the sum of three pixels along a diagonal.
struct PoolingRatios {
    std::array<float, 3> sharp{1.0f, 1.0f, 1.0f};
    std::array<float, 3> line{1.0f, 1.0f, 1.0f};
    std::array<float, 3> diagonal{1.0f, 1.0f, 1.0f};
    /// All 1: noise independent between pixels.
    [[nodiscard]] bool independent() const;
    /// Empty when every ratio is finite and in [kMin, kMax]; else what is wrong (one line).
    [[nodiscard]] std::string validate() const;
    /// The file key of the first ratio out of range ("sharp_ratio", "line_ratio",
    /// "diagonal_ratio"), or nullptr.
    [[nodiscard]] const char* invalid_key() const;
    /// Measured ratios all within kIndependent of 1 are taken as 1 (noise
    /// independent between pixels; the pair estimate reads 0.95-0.97 on
    /// such frames, from the texture it leaves): a variance 8% off moves a
    /// test's sigma by 4%, and the extractor then runs its kernel without
    /// the products. A demosaic's ratios are far below (0.43-0.69). Returns
    /// the ratios so snapped.
    [[nodiscard]] PoolingRatios snapped() const;
    static constexpr float kIndependent = 0.08f;
    /// The three per-channel arrays in kKeys' order (sharp, line, diagonal).
    [[nodiscard]] std::array<std::array<float, 3>*, 3> fields() { return {&sharp, &line, &diagonal}; }
    [[nodiscard]] std::array<const std::array<float, 3>*, 3> fields() const { return {&sharp, &line, &diagonal}; }
    /// The file keys, in the order sharp, line, diagonal.
    static constexpr const char* kKeys[3] = {"sharp_ratio", "line_ratio", "diagonal_ratio"};
    static constexpr float kMin = 0.05f, kMax = 4.0f;
    bool operator==(const PoolingRatios&) const = default;
};

/// Per channel (R, G, B), the standard deviation of a pixel's 8-bit code
/// value between frames at each mean code level (EMVA 1288's temporal
/// noise, after the camera's tone curve): what the calibration routine
/// measures on its white-target frames and what a rig file may carry.
/// Measured at the scale the extractor pools at: the spread of the code
/// pooled over 3x3 with weights (1 2 1) x (1 2 1) / 16, divided by that
/// pooling's gain for independent pixels (sqrt(36 / 256)). For noise
/// independent between pixels this is the pixel's own sigma; after a
/// demosaic, which shares each photosite's noise among its neighbours, it
/// is larger than the pixel's own, and it is what the extractor's pooled
/// statistics see.
/// Levels strictly increase within 0..255; sigmas are positive.
struct NoiseCurve {
    std::vector<float> level;
    std::array<std::vector<float>, 3> sigma;
    /// The analog gain the curve was taken at (informational).
    double analog_gain = 1.0;
    /// The other estimates' noise relative to the curve (all 1 when the
    /// pixels' noise is independent).
    PoolingRatios pooling;

    [[nodiscard]] bool empty() const { return level.empty(); }
    /// Empty when usable; otherwise what is wrong (one line).
    [[nodiscard]] std::string validate() const;
    /// Sigma of channel c at a code level, interpolated linearly between
    /// samples and held constant beyond the first and last.
    [[nodiscard]] float sigma_at(int channel, float level) const;
    /// The curve of the rounded 8-bit mean of `frames` frames of a still
    /// scene (PairAverage): each variance divided by `frames`, plus the
    /// rounding's 1/12 code^2, which is independent between pixels, so the
    /// pooling ratios move toward 1 by its share (at the channel's mean
    /// variance). `frames` <= 1: the curve itself.
    [[nodiscard]] NoiseCurve averaged(int frames) const;

    /// The virtual rig's default sensor (an IMX296-class global-shutter
    /// sensor at analog gain 1 behind an sRGB tone curve,
    /// docs/virtual-rig.md): the fallback when no rig or calibration file
    /// gives a curve.
    static NoiseCurve default_sensor();
};

/// The noise curve estimated from a flash pair itself (M1 and M2 of one
/// scene, same exposure), for frames that come without a measured curve: a
/// photograph pair, a camera not calibrated yet. Both frames see the same
/// surfaces lit by the whole ring, so per channel M1 ~ alpha M2 with the
/// ratio alpha smooth wherever no shadow or highlight falls (texture and
/// surface colour are factors common to both, which a tone curve that is a
/// power keeps as factors). With alpha the ratio of 8x8 blocks' sums
/// (bilinear between block centres), e = M1 - alpha M2 holds the two frames'
/// noise and none of the texture; pooled as the extractor pools,
/// P = (1 2 1) x (1 2 1) / 16 of e over sqrt(1 + alpha^2), and compared with
/// the pooled values 5 px away on either side, b = P(x) - (P(x - 5) +
/// P(x + 5)) / 2 (along rows and columns; zero on a ramp), whose windows
/// share no pixel nor a demosaic's neighbours: b's spread is
/// sqrt(1.5 x 36 / 256) times the curve's sigma (NoiseCurve: at the pooling's
/// scale), whether the pixel noise is independent or correlated by a
/// demosaic. sigma per channel and level bin (`bin_codes` wide, by the
/// window's mean over both frames) is the median |b| / 0.6745 over that,
/// robust to the windows a shadow edge or a highlight spoils. Windows with a
/// clipped code (0 or 255), with alpha outside [1 / max_ratio, max_ratio],
/// or whose own 3x3 ratio leaves alpha by more than `local_ratio` (a shadow,
/// a colour step, a highlight of one LED's hue) are skipped. A channel's bin needs `min_samples` values and each
/// channel two such bins; where a channel has too few in a bin another
/// channel sampled (a coloured surface: bright red, dark blue), its sigma is
/// interpolated between its own bins.
///
/// The curve's PoolingRatios come from a second pass over the windows whose
/// M1 + M2 is flat (its spread over the window no more than its noise at
/// the first pass's sigma): b of the broad pooling and of the other
/// estimates along rows, each over its own gain for independent pixels; a
/// ratio is the square of their medians' ratio (1 where a channel has fewer
/// than 4 `min_samples` such windows).
///
/// Returns the curve (levels: the bins' mean levels; beyond the lowest and
/// the highest, the end's sigma held every 16 codes out to 0 and 255, so
/// that NoiseModel::fit() does not extrapolate a quadratic) or, when a
/// channel has fewer than two bins, an empty curve and the reason in `why`.
/// An ISP's spatial denoising lowers what it measures, as it lowers the
/// noise the extractor sees; a temporal denoiser across M1 and M2 breaks
/// the method itself (the libcamera backend turns both off).
struct NoiseEstimateOptions {
    int bin_codes = 8;
    double max_ratio = 1.25;
    double local_ratio = 1.1;
    int min_samples = 500;
};
[[nodiscard]] NoiseCurve estimate_noise_curve(const ColorView& m1, const ColorView& m2, std::string& why,
                                              const NoiseEstimateOptions& options = {});

/// Variance of a code value at mean level v, per channel:
///   var_c(v) = c0[c] + c1[c] v + c2[c] v^2   (code values squared),
/// fitted to a NoiseCurve. Floored at `floor` (the 8-bit quantization
/// variance, 1/12) wherever the fit dips below it.
struct NoiseModel {
    std::array<float, 3> c0{1.0f, 1.0f, 1.0f};
    std::array<float, 3> c1{0.0f, 0.0f, 0.0f};
    std::array<float, 3> c2{0.0f, 0.0f, 0.0f};
    float floor = 1.0f / 12.0f;
    /// The curve's PoolingRatios, carried to the extractor unchanged.
    PoolingRatios pooling;

    /// Least-squares fit of sigma^2 (weighted by 1/sigma^4, so relative
    /// errors count) over the curve's levels; a curve of one or two levels
    /// gives a constant or a line.
    static NoiseModel fit(const NoiseCurve& curve);
    [[nodiscard]] float variance(int channel, float level) const;
    /// Largest |fitted sigma / curve sigma - 1| over the curve's samples.
    [[nodiscard]] double max_relative_error(const NoiseCurve& curve) const;
};

} // namespace rfcam
