// SPDX-License-Identifier: MIT
// The calibration routine: sweep every sub-LED, fit each LED's response, solve the duties, verify.
//
// With a white target in view: an ambient frame; each sub-LED channel of all
// LEDs together at a series of duties (the paper's Fig. 5); the same per LED
// (the extension: every LED has its own response); a linear fit with offset
// and cross-talk per LED; a bounded least-squares solve for the duties of H
// and H-bar at one common value; a final capture of each LED alone with its
// solved duties to verify hue and saturation. docs/calibration.md.
#pragma once

#include "calibration_file.hpp"
#include "calibration_rig.hpp"

#include <atomic>
#include <functional>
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

struct CalibrationResult {
    CalibrationData data;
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
/// mode=per-led|shared max-residual=R max-hue-error=DEG naive=on|off.
std::string parse_calibration_options(const std::vector<std::string>& words, CalibrationOptions& out);

/// The mean color of a region, as fractions of full scale, and the share of
/// its pixels with a channel at 254 or 255.
struct RegionStats {
    Vec3d mean{};
    double clipped = 0.0;
};
RegionStats region_stats(const ColorImage& image, const std::array<int, 4>& roi);
/// The ROI the options give for a frame size (the default central half).
std::array<int, 4> resolve_roi(const std::array<int, 4>& roi, int width, int height);

} // namespace rfcam::calib
