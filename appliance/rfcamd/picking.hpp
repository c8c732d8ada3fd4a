// SPDX-License-Identifier: MIT
// Bin picking in the appliance: part models by name (built-in or model file), and the JSON of
// detections that `rfcam pick` writes to poses.json and rfcamd sends in POSES (docs/picking.md).
#pragma once

#include "rfcam/pose/matcher.hpp"

#include <nlohmann/json.hpp>

#include <cstddef>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::picking {

/// "flange-shaft, l-bracket, t-bar": the built-in models.
std::string builtin_model_names();
/// True when `name` names a model file rather than a built-in model (it has a '/' or ends in ".toml").
bool is_model_file(const std::string& name);
/// Reads a model file (TOML: name, rest_rpy_deg, tilt_a_deg, tilt_b_deg,
/// symmetry_z, [[box]], [[cylinder]]; docs/picking.md). Empty on success,
/// else one line starting with the path.
std::string load_model_file(const std::string& path, pose::PartModel& out);
/// A model file holds a few primitives: more than this is refused unread.
inline constexpr std::size_t kMaxModelFileBytes = std::size_t{1} << 20;
/// The same from the file's text; `path` names it in errors.
std::string parse_model_toml(std::string_view text, const std::string& path, pose::PartModel& out);
/// A model as `rfcam pick --model` takes it: a built-in name, or a model file
/// (relative paths against `base_dir` when it is not empty). Empty on success,
/// else one line ("unknown model 'x' (flange-shaft, ..., or a model file)").
std::string resolve_model(const std::string& name, const std::string& base_dir, pose::PartModel& out);

/// One detection as poses.json and POSES carry it: model, x_mm, y_mm, z_mm,
/// roll_deg, pitch_deg, yaw_deg, rotation (3x3, camera <- part, rows), score,
/// cost_px, coverage, u_px, v_px (the part origin's image position) and
/// matched_segments ([x0, y0, x1, y1] pixels).
template <class Json> Json detection_json(const pose::Detection& d, const pose::Intrinsics& cam) {
    Json segs = Json::array();
    for (const auto& s : d.matched) segs.push_back({s.x0, s.y0, s.x1, s.y1});
    Json rot = Json::array();
    for (const auto& row : d.pose.R.m) rot.push_back({row[0], row[1], row[2]});
    double u = 0.0, v = 0.0;
    if (d.pose.t.z > 0.0) cam.project(d.pose.t, u, v);
    return Json{{"model", d.model},         {"score", d.score},           {"x_mm", d.x_mm},
                {"y_mm", d.y_mm},           {"z_mm", d.z_mm},             {"roll_deg", d.roll_deg},
                {"pitch_deg", d.pitch_deg}, {"yaw_deg", d.yaw_deg},       {"u_px", u},
                {"v_px", v},                {"rotation", rot},            {"cost_px", d.cost_px},
                {"coverage", d.coverage},   {"matched_segments", segs}};
}

} // namespace rfcam::picking
