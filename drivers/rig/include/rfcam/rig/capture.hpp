// SPDX-License-Identifier: MIT
// A whole virtual capture: scene + ring + light + sensor -> every image and the ground truth.
//
// This is what `rfcam sim render` writes and what `rfcam eval` scores: M1,
// M2, one flash per LED, ambient, white, and the ground truth, all in memory.
// The configuration round-trips through scene.toml so a render is reproducible.
#pragma once

#include "rfcam/pipeline/extractor.hpp"
#include "rfcam/rig/ground_truth.hpp"
#include "rfcam/rig/renderer.hpp"
#include "rfcam/rig/scene.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace rfcam::sim {

/// Everything a render depends on. Defaults: the paper's 8-LED ring with an
/// ideal response, some ambient light, some sensor noise.
struct SimConfig {
    SceneRequest scene;
    RingModel ring = RingModel::regular(8);
    std::string rig_name = "rainbow-8";
    /// > 0: LED responses drawn with RingModel::randomize_response(spread, seed).
    double led_spread = 0.0;
    LightModel light;
    SensorModel sensor;
    /// Exposure of the conventional set (flash_i and ambient) relative to
    /// M1/M2/white. 0: auto, so one LED at full white gets as much light as
    /// the white frame (N/2 for an evenly spaced ring), as a multi-flash
    /// camera would expose its single flashes. With auto exposure they get it
    /// as M1 does: exposure up to the sensor's ae_max_exposure_ms, then
    /// analog gain up to ae_max_gain. The ambient image shares the flashes'
    /// exposure and gain because it is subtracted from them.
    double flash_exposure_scale = 0.0;
    /// > 1: a low-light variant. The scene gets 1/low_light_gain of the light
    /// (LEDs and ambient) and auto exposure may not expose longer than it
    /// would with all of it, so the camera raises its analog gain by this
    /// factor, as it does in a dim room.
    double low_light_gain = 1.0;
    /// > 1: M1 and M2 are each the rounded mean of this many frames of the
    /// still scene, each with its own noise (PairAverage, as rfcamd's
    /// `average_pairs` gives them), and the capture's noise curve is
    /// NoiseCurve::averaged(pairs). 1..PairAverage::kMaxPairs.
    int pairs = 1;
};

/// Default configuration for a scene name, seed and LED count.
SimConfig default_config(std::string_view scene, std::uint64_t seed = 1, int leds = 8);

/// The frames of one capture and its ground truth.
struct CaptureSet {
    Scene scene;
    RingModel ring;   // as rendered (responses filled in when spread > 0)
    double exposure_ms = 0.0;
    double analog_gain = 1.0;     // as auto exposure set it
    NoiseCurve noise;             // the temporal noise of M1 and M2 (VirtualRig::noise_curve, averaged over `pairs`)
    bool unmixed = false;         // CaptureOptions::unmix_colour took a colour matrix out of every image
    double ref_distance_mm = 0.0; // where the LED power applies (auto: median depth)
    double flash_exposure_ms = 0.0; // exposure of flash_i and ambient (at most the sensor's ae_max_exposure_ms)
    double flash_analog_gain = 1.0; // their gain: M1's, raised where their exposure met that limit
    ColorImage m1, m2, white, ambient;
    std::vector<ColorImage> flashes; // LED i alone in white
    GroundTruth truth;

    /// Views of the images, as the extractors take them.
    [[nodiscard]] Frames frames() const;
};

/// Which images render_capture_set() makes (all by default).
struct CaptureOptions {
    bool flashes = true; // N single-LED images (conventional)
    bool white = true;
    bool ambient = true;
    /// Where the sensor's colour matrix is not the identity: every image
    /// with the matrix taken out (ColourUnmixer, as rfcamd does with the
    /// matrix a camera reports), and `noise` that of the unmixed frames (the
    /// same sensor with the identity matrix, its gains kept).
    bool unmix_colour = false;
};

/// Builds the scene, sets up the rig and renders every image. `rig` may be
/// passed to reuse its buffers across captures. Returns empty on success.
std::string render_capture_set(const SimConfig& config, CaptureSet& out, const CaptureOptions& options = {});
std::string render_capture_set(const SimConfig& config, VirtualRig& rig, CaptureSet& out,
                               const CaptureOptions& options = {});

/// The noise seed of one image of a capture (m1 = 1, m2 = 2, white = 3,
/// ambient = 4, flash i = 16 + i, the further pairs of an average
/// 1000 + 2 j and 1001 + 2 j for j = 1, 2, ...), mixed with the scene seed.
std::uint64_t image_noise_seed(std::uint64_t scene_seed, int image_id);

/// scene.toml text: every parameter of the config (and, as comments, what
/// setup derived, e.g. the auto exposure).
std::string config_to_toml(const SimConfig& config, const CaptureSet* rendered);
/// Parses scene.toml text. Returns empty on success, else "SOURCE: problem".
std::string parse_config_toml(std::string_view text, const std::string& source_name, SimConfig& out);
std::string load_config_file(const std::string& path, SimConfig& out);

/// Writes m1.png, m2.png, flash_<i>.png, ambient.png, white.png,
/// gt_edges.png, gt_labels.png, gt_shadow_<i>.png, rig.toml and scene.toml
/// into `dir` (created if missing). Returns empty on success.
std::string write_capture_set(const std::string& dir, const SimConfig& config, const CaptureSet& capture);

/// A suggested evaluation suite: every procedural scene at 640x480 with
/// seed 1 (and seed 2 for bin), the Middlebury scenes at native size when
/// their files are found, and the RGB rig on `shapes` for Feris.
std::vector<SimConfig> default_suite();

} // namespace rfcam::sim
