// SPDX-License-Identifier: MIT
// Evaluation harness: renders a suite of virtual-rig scenes, runs every
// extraction method on each and scores it against the rig's ground truth.
#pragma once

#include "edge_score.hpp"
#include "rfcam/pipeline/canny.hpp"
#include "rfcam/pipeline/extractor.hpp"
#include "rfcam/rig/capture.hpp"

#include <functional>
#include <string>
#include <vector>

namespace rfcam::eval {

/// A method as evaluated: an extractor kind plus its parameter variant.
struct MethodSpec {
    std::string name; // "two-shot", "two-shot-hexagon", "two-shot-normalized", "single-shot", ...
    Method method = Method::TwoShot;
    HsPlane hs_plane = HsPlane::Hsv;
    bool normalize = false; // TwoShotParams::normalize
    /// Method::TwoShot's noise curve: the camera's own (as a calibration
    /// measures it), the one estimated from M1 and M2 themselves
    /// (estimate_noise_curve(), as `rfcam extract` does for a rig file
    /// without [noise]), or the default sensor's (IMX296 class at gain 1,
    /// what an uncalibrated camera got before the estimate).
    enum class Noise { Camera, Estimated, DefaultSensor } noise = Noise::Camera;
};

/// The methods of "all", in report order.
std::vector<MethodSpec> all_methods();
/// Methods scored only when named: "two-shot-default-noise".
std::vector<MethodSpec> extra_methods();
/// Parses "all" or a comma-separated list of names. Returns empty on success.
std::string parse_methods(const std::string& list, std::vector<MethodSpec>& out);

/// "default": the rig's default_suite(); "quick": four small scenes for tests.
std::string make_suite(const std::string& name, std::vector<sim::SimConfig>& out);

struct Result {
    std::string scene;  // e.g. "bin-s2"
    std::string method;
    bool ran = false;   // false when the method does not apply to the scene's rig
    EdgeScore score;
    double ms = 0.0;    // extraction time
    std::string implementation; // Extractor::implementation(): "fast-avx512", "reference", ...
};

/// The camera a scene was rendered through (report.json's "sensor"): the
/// auto exposure's result and the variants of `rfcam eval --demosaic`,
/// `--isp` and `--pairs`.
struct SensorRecord {
    double exposure_ms = 0.0, analog_gain = 1.0;
    sim::SensorModel model; // its demosaic, white_balance and ccm are reported
    int pairs = 1;
    bool unmixed = false; // the colour matrix was taken out of the frames
    float ring_chroma = 1.0f; // sim::ring_chroma(): the two-shot methods' TwoShotParams::ring_chroma
};

struct SceneOutcome {
    std::string scene;
    int width = 0, height = 0, leds = 0;
    std::vector<Result> results;
    SensorRecord sensor;
};

struct Report {
    std::vector<SceneOutcome> scenes;
    std::vector<std::string> methods;
    double seconds = 0.0;
};

using Progress = std::function<void(const std::string& line)>;

/// Runs the suite, writing per scene `<scene>.png` (a montage: M1, M2, the
/// two-shot confidence, ground truth and each method's edges) into `out_dir`.
/// Returns empty on success.
/// With `unmix_colour`, a colour matrix other than the identity is taken out
/// of every image before the methods (sim::CaptureOptions::unmix_colour, as
/// rfcamd does with the matrix the camera reports). The methods run as
/// make_extractor() builds them with `impl`: by default the fast path where
/// it implements the method (what rfcamd runs, the reference's output bit
/// for bit), Implementation::Reference the scalar reference everywhere.
std::string run(const std::vector<sim::SimConfig>& suite, const std::vector<MethodSpec>& methods,
                const std::string& out_dir, Report& report, const Progress& progress, bool unmix_colour = true,
                Implementation impl = Implementation::Fast);

/// report.md (a table method x scene of F1, with P/R and orientation below).
std::string to_markdown(const Report& r);
/// report.json.
std::string to_json(const Report& r);

} // namespace rfcam::eval
