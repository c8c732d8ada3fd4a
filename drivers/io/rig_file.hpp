// SPDX-License-Identifier: MIT
// The rig file (RIG.toml): LED ring geometry and optional extractor parameters.
//
//   name = "rainbow-8"          # optional
//   radius_mm = 30.0            # optional: ring radius (used by the virtual rig)
//   [[led]]                     # one table per LED, in ring order
//   angle_deg = 0.0             # image direction from the lens center to the LED
//   hue_deg = 0.0               # the LED's hue in M1 (M2: hue_deg + 180)
//   [extractor.two_shot]        # optional, see ExtractorParams: the noise-aware method
//   low = 0.04                  #   (k, hue_tolerance_deg, low, high, significance, shrink, line_pooling,
//                               #   chain_min_pixels, chain_elongation, chain_fraction, chain_bridge_px,
//                               #   chain_reach, chain_drop)
//   [extractor.two_shot_paper]  # the paper's Equation 1 (also hs_plane, normalize, dark_floor)
//   [noise]                     # optional: the camera's temporal noise (a NoiseCurve)
//   analog_gain = 1.0           #   the gain it was taken at (informational)
//   level = [16, 32, 64, 128]   #   mean 8-bit code levels, strictly increasing in 0..255
//   sigma = [2.0, 1.7, 1.5, 1.3] #  sigma of the code between frames at each level, or
//                               #   sigma_r, sigma_g, sigma_b per channel
//
// Every key is checked: an unknown key or a bad value is an error naming the
// file, the key and the problem. Without [noise] the noise-aware two-shot
// method assumes NoiseCurve::default_sensor() (docs/daemon.md, "Noise curve").
#pragma once

#include "rfcam/pipeline/params.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <optional>
#include <string>
#include <string_view>

namespace rfcam {

struct RigFile {
    std::string name;
    std::optional<double> radius_mm;
    Rig rig;
    /// Includes params.two_shot.noise = NoiseModel::fit(noise) when the file
    /// has a [noise] table (else the default sensor's fit, the TwoShotParams default).
    ExtractorParams params;
    /// The [noise] table; empty when the file has none.
    NoiseCurve noise;
    /// Whether [extractor.two_shot] sets ring_chroma (else rfcamd takes it
    /// from the calibration's saturation).
    bool ring_chroma_given = false;
};

/// Parses rig TOML text. Returns an empty string on success, otherwise a
/// one-line error that starts with `source_name`.
std::string parse_rig_toml(std::string_view text, const std::string& source_name, RigFile& out);
/// Reads and parses a rig file.
std::string load_rig_file(const std::string& path, RigFile& out);
/// The TOML text of a rig file (extractor parameters included when given;
/// the [noise] table whenever `rig.noise` is not empty).
std::string rig_to_toml(const RigFile& rig, bool with_params);

/// A [noise] table's TOML text (as the rig and the calibration file carry
/// it): "[TABLE]", analog_gain, level and `sigma` when the three channels
/// are alike, else sigma_r, sigma_g and sigma_b; every value reads back to
/// the same float. Empty for an empty curve.
std::string noise_to_toml(const NoiseCurve& curve, const std::string& table = "noise");
/// NoiseCurve::validate() with the key of the [noise] table it concerns:
/// "noise.level: noise curve: levels must strictly increase",
/// "noise.sigma_g: noise curve: ..." (`sigma` instead of the channel keys when
/// the file gave one `sigma` for all three). Empty when the curve is usable.
std::string noise_curve_error(const NoiseCurve& curve, bool one_sigma, const std::string& table = "noise");

} // namespace rfcam
