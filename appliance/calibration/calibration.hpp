// SPDX-License-Identifier: MIT
// The calibration routine: sweep every sub-LED, fit each LED's response, solve the duties, verify.
//
// With a white target in view: an ambient frame; each sub-LED channel of all
// LEDs together at a series of duties (the paper's Fig. 5); the same per LED
// (the extension: every LED has its own response); a linear fit with offset
// and cross-talk per LED; a bounded least-squares solve for the duties of H
// and H-bar at one common value; a final capture of each LED alone with its
// solved duties to verify hue and saturation; pairs of all-white frames at a
// series of exposures for the camera's noise curve (EMVA 1288's temporal
// noise). Every frame is decoded through the camera's tone curve before the
// LED fits (they assume linear values). docs/calibration.md.
#pragma once

#include "calibration_file.hpp"
#include "calibration_rig.hpp"

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

namespace rfcam::calib {

struct CalibrationOptions {
    /// Measured region (pixels); width or height 0: the central region of
    /// half the frame's width and height.
    std::array<int, 4> roi{0, 0, 0, 0};
    int levels = 5;            // duty steps per sub-LED, evenly from min_duty to max_duty
    double min_duty = 0.2;     // lowest sweep step (above any plausible dead zone)
    double max_duty = 1.0;     // ceiling for sweeps and solved duties
    /// Exposure of the per-LED sweeps; <= 0: 2 x the rig's nominal. The
    /// all-LED sweep is exposed 1/N as long, so its signal per duty matches.
    double exposure_ms = 0.0;
    bool per_led = true;       // false: one shared response for every LED (the paper)
    bool measure_naive = true; // also measure the uncalibrated hues (ideal HSV duties)
    /// The camera's tone curve; unset: what the rig reports (CalibrationRig::tone_curve()).
    std::optional<CameraTone> tone;
    /// The noise curve (docs/calibration.md, "Noise"): per target level (mean
    /// 8-bit code), two all-white frames at the exposure that should give it.
    bool measure_noise = true;
    std::vector<double> noise_levels{16, 24, 32, 48, 64, 96, 128, 160, 192, 224};
    /// A level whose frames have more than this share of a channel's region
    /// pixels at code 0 or 255 is dropped (clipped noise reads too low).
    double noise_max_clipped = 0.005;
    // Refusals.
    double min_signal = 0.03;  // weakest sub-LED at max_duty must add this (fraction of full scale)
    double max_clipped = 0.002; // share of ROI pixels with a channel at 254+ that counts as saturated
    double max_residual = 0.02; // worst per-LED fit residual (relative RMS)
    double max_hue_error_deg = 3.0; // verification: every LED's measured hue within this
};

/// Per LED: what calibration changed.
struct LedReport {
    double target_hue_deg = 0.0;        // H (H-bar target is +180)
    double naive_hue_error_deg = -1.0;  // ideal HSV duties, measured (H); -1: not measured
    double naive_hbar_hue_error_deg = -1.0;
    double naive_saturation = -1.0;
    double model_hue_error_deg = 0.0;   // solved duties through the fitted model (worst of H, H-bar)
    double model_saturation = 0.0;      // (lower of H, H-bar)
    double hue_error_deg = 0.0;         // measured with the solved duties (worst of H, H-bar)
    double saturation = 0.0;            // measured (lower of H, H-bar)
    double value_error = 0.0;           // measured value / common value - 1 (worst of H, H-bar)
};

/// One measured noise level: a pair of all-white frames.
struct NoiseSample {
    double exposure_ms = 0.0;
    Vec3d mean{};  // per channel, mean code of the two frames over the region
    Vec3d sigma{}; // per channel, sqrt(var(frame1 - frame2) / 2), code values
    /// Per channel, the PoolingRatios of the difference: the variance of its
    /// sharp pooling, of its three-pixel lines along rows and columns, and
    /// along diagonals, each over its sum of squared weights, over the same
    /// of the 3x3 pooling (1 for noise independent between pixels).
    Vec3d sharp_ratio{1.0, 1.0, 1.0}, line_ratio{1.0, 1.0, 1.0}, diagonal_ratio{1.0, 1.0, 1.0};
};

struct CalibrationResult {
    CalibrationData data; // data.noise: the curve from noise_samples (empty when none was usable)
    std::vector<NoiseSample> noise_samples; // as measured, in capture order
    /// Per level of data.noise: the mean exposure of the samples it came from.
    std::vector<double> noise_exposure_ms;
    std::vector<LedReport> leds;
    LedModel ring_model;          // the all-LED sweep's fit (mean LED), the paper's response
    double ring_consistency = 0.0; // |mean per-LED A - ring A| / |ring A| (relative)
    int frames = 0;               // frames captured
    double worst_hue_error_deg = 0.0, worst_naive_hue_error_deg = 0.0;
};

/// One progress line per step ("sweep R all LEDs: duty 0.60 -> ...").
using ProgressFn = std::function<void(const std::string& line)>;

/// Runs the whole routine. Returns empty on success (result filled), else
/// why it refused: "target too dark: ...", "target saturated: ...", "fit
/// poor: ...", "verification failed: ...", "cancelled", or a rig error.
/// `cancel` (optional) is polled between frames.
std::string run_calibration(CalibrationRig& rig, const CalibrationOptions& options, const ProgressFn& progress,
                            CalibrationResult& result, const std::atomic<bool>* cancel = nullptr);

/// Parses "key=value" words of the console's `calibrate` command into
/// options: roi=X,Y,W,H levels=N min-duty=D max-duty=D exposure-ms=E
/// mode=per-led|shared max-residual=R max-hue-error=DEG naive=on|off
/// tone=auto|srgb|linear|gamma|gamma:G noise=on|off.
std::string parse_calibration_options(const std::vector<std::string>& words, CalibrationOptions& out);

/// The mean color of a region, as fractions of full scale, and the share of
/// its pixels with a channel at 254 or 255.
struct RegionStats {
    Vec3d mean{};
    double clipped = 0.0;
};
/// With `decode` (CameraTone::decode_table()), the mean of the decoded
/// (linear) values; without, of the codes / 255.
RegionStats region_stats(const ColorImage& image, const std::array<int, 4>& roi,
                         const std::array<double, 256>* decode = nullptr);

/// Temporal noise of a pair of frames of the same light (EMVA 1288): per
/// channel, the mean code of both over the region; sigma at the
/// extractor's scale (NoiseCurve): sqrt(var(P(a - b)) / (2 x 36 / 256)) with
/// P the (1 2 1) x (1 2 1) / 16 pooling over the region's interior (the
/// difference removes PRNU and shading; for independent pixel noise this is
/// the pixel's sigma, after a demosaic more); the pixel's own
/// sqrt(var(a - b) / 2); and the largest share of a channel's pixels at code
/// 0 or 255 in either frame.
struct PairNoise {
    Vec3d mean{}, sigma{}, pixel_sigma{};
    Vec3d sharp_ratio{1.0, 1.0, 1.0}, line_ratio{1.0, 1.0, 1.0}, diagonal_ratio{1.0, 1.0, 1.0}; // as NoiseSample's
    double clipped = 0.0;
};
PairNoise pair_noise(const ColorImage& a, const ColorImage& b, const std::array<int, 4>& roi);
/// The noise curve of measured pairs: a level per sample (the mean of its
/// channels' means), sorted, levels closer than `merge_codes` merged; each
/// channel's sigma interpolated at those levels from its own (mean, sigma)
/// points; levels rounded to 0.01 code, sigmas to 0.001; the PoolingRatios
/// the mean of the samples' (to 0.001). `exposure_ms`
/// (optional) gets each level's mean exposure.
NoiseCurve noise_curve_of(const std::vector<NoiseSample>& samples, double analog_gain, double merge_codes = 1.0,
                          std::vector<double>* exposure_ms = nullptr);
/// The ROI the options give for a frame size (the default central half).
std::array<int, 4> resolve_roi(const std::array<int, 4>& roi, int width, int height);

} // namespace rfcam::calib
