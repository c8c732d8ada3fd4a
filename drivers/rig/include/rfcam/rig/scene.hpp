// SPDX-License-Identifier: MIT
// Scenes of the virtual rig: a pinhole camera's depth, albedo, normals and gloss per pixel.
//
// A scene is what the renderer needs to light a picture: for every pixel the
// depth along the optical axis of the surface it sees, that surface's linear
// RGB albedo, its normal and its Blinn-Phong gloss. Scenes come from a name,
// a seed and a size (procedural, ray cast from boxes, cylinders, spheres and
// planes) or from files (a disparity PNG plus an image, e.g. Middlebury).
// Axes are the camera's: x right, y down (image axes), z forward (depth).
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::sim {

struct Vec3 {
    double x = 0.0, y = 0.0, z = 0.0;
};

/// Pinhole camera. Pixel centers sit at integer coordinates; the ray of pixel
/// (x, y) is ((x - cx) / focal_px, (y - cy) / focal_px, 1).
struct Camera {
    int width = 0;
    int height = 0;
    double focal_px = 0.0;
    double cx = 0.0;
    double cy = 0.0;

    /// The default camera of a size: principal point at the image center and
    /// a diagonal field of view of about 58 degrees at every size (so a scene
    /// frames the same at every resolution, and shadows scale with it).
    static Camera for_size(int width, int height);
};

/// A part of a bin scene as placed: its model (a built-in model of
/// rfcam/pose/model.hpp), its pose in the camera frame and how much of it the
/// camera sees (visible_fraction 1: nothing lies on it).
struct PartTruth {
    std::string model;
    Vec3 position_mm;               // the part's origin, camera frame (x right, y down, z forward)
    std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1}; // camera <- part, row-major
    int visible_px = 0;             // pixels where the camera sees this part
    int area_px = 0;                // pixels it covers alone (in the image)
    double visible_fraction = 0.0;  // visible_px / area_px
};

struct Scene {
    std::string name;
    Camera camera;
    Plane<float> depth_mm;             // > 0 everywhere
    std::array<Plane<float>, 3> albedo; // linear RGB in [0, 1]
    /// Unit surface normals facing the camera. Empty: computed from depth.
    std::array<Plane<float>, 3> normal;
    /// Blinn-Phong weight and exponent. Empty specular: Lambertian only.
    Plane<float> specular;
    Plane<float> shininess;
    /// Direction (camera axes) from which the ambient light mostly comes,
    /// e.g. the room's ceiling: surfaces facing it get more ambient light.
    Vec3 ambient_up{0.0, -1.0, 0.0};
    /// Bin scenes: every part's model, pose and visibility (empty elsewhere).
    std::vector<PartTruth> parts;
    /// Bin scenes: the floor the parts rest on, a plane in the camera frame:
    /// points p with dot(support_normal, p) >= support_offset_mm are on or
    /// above it (support_normal: unit, toward the camera).
    bool has_support = false;
    Vec3 support_normal{0.0, 0.0, -1.0};
    double support_offset_mm = 0.0;

    [[nodiscard]] int width() const { return camera.width; }
    [[nodiscard]] int height() const { return camera.height; }
    [[nodiscard]] bool has_specular() const { return specular.width() > 0; }
    /// Empty when the maps are consistent and finite; otherwise what is wrong.
    [[nodiscard]] std::string validate() const;
    /// Fills `normal` from the depth map if it is empty (one-sided
    /// differences, taking the side with the smaller depth step so normals
    /// stay on their surface at depth edges).
    void ensure_normals(int smoothing_radius_px = 0);
};

/// What to build: a named scene, its seed and size.
struct SceneRequest {
    std::string name = "boxes";
    std::uint64_t seed = 1;
    int width = 640;
    int height = 480;
    /// File scenes (cones, teddy) keep their native size unless this is set.
    bool size_given = false;
    /// Folder holding `cones/`, `teddy/` (Middlebury); empty: found_data_dir().
    std::string data_dir;
    /// File scenes give disparity d only: depth = focal_px * baseline_mm / d.
    /// With a ring of radius r, shadows are d_step * r / baseline_mm pixels wide.
    double baseline_mm = 120.0;
};

struct SceneInfo {
    std::string_view name;
    std::string_view description;
    bool from_files;
};

/// Every scene name with a one-line description, in a stable order.
std::span<const SceneInfo> scene_catalog();
bool is_scene_name(std::string_view name);

/// Checks a size: each side 16..4096 and at most 4.2 megapixels.
std::string check_size(int width, int height);

/// Builds a scene. Procedural scenes are pure functions of (name, seed, size);
/// file scenes read `data_dir`. Returns an empty string on success, otherwise
/// a one-line error (unknown name, bad size, missing or unreadable file).
std::string make_scene(const SceneRequest& request, Scene& out);

/// Builds a scene from a disparity map (8-bit, `disparity_scale` units per
/// pixel of disparity, 0 unknown: filled from the farther neighbour) and an
/// sRGB image used as albedo. Resamples to width x height when they differ
/// from the disparity map's (disparities scale with the width).
std::string scene_from_disparity(std::string name, const Plane<std::uint8_t>& disparity, double disparity_scale,
                                 const ColorImage& image, int width, int height, double baseline_mm,
                                 Scene& out);

/// The Middlebury data folder: $RFCAM_DATA_DIR/middlebury or ../shared/data/middlebury
/// found walking up from the executable and from the working directory.
/// Empty when none exists.
std::string found_data_dir();

} // namespace rfcam::sim
