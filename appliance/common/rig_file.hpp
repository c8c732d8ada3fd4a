// SPDX-License-Identifier: MIT
// The rig file (RIG.toml): LED ring geometry and optional extractor parameters.
//
//   name = "rainbow-8"          # optional
//   radius_mm = 30.0            # optional: ring radius (used by the virtual rig)
//   [[led]]                     # one table per LED, in ring order
//   angle_deg = 0.0             # image direction from the lens center to the LED
//   hue_deg = 0.0               # the LED's hue in M1 (M2: hue_deg + 180)
//   [extractor.two_shot]        # optional, see ExtractorParams
//   low = 0.12
//
// Every key is checked: an unknown key or a bad value is an error naming the
// file, the key and the problem.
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
    ExtractorParams params;
};

/// Parses rig TOML text. Returns an empty string on success, otherwise a
/// one-line error that starts with `source_name`.
std::string parse_rig_toml(std::string_view text, const std::string& source_name, RigFile& out);
/// Reads and parses a rig file.
std::string load_rig_file(const std::string& path, RigFile& out);
/// The TOML text of a rig file (extractor parameters included when given).
std::string rig_to_toml(const RigFile& rig, bool with_params);

} // namespace rfcam
