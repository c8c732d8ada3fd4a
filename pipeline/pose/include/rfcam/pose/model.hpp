// SPDX-License-Identifier: MIT
// Part models for bin picking: unions of boxes and cylinders in part millimetres,
// ray cast into depth and rendered into the depth edges a ring of LEDs would show.
#pragma once

#include "rfcam/pose/geometry.hpp"

#include <string>
#include <string_view>
#include <vector>

namespace rfcam::pose {

struct Primitive {
    enum class Kind { Box, Cylinder } kind = Kind::Box;
    V3 center;  // part coordinates (mm)
    M3 rot;     // primitive -> part
    V3 half;    // Box: half extents; Cylinder: (radius, -, half length), axis along its local z
};

struct PartModel {
    std::string name;
    std::vector<Primitive> prims;
    /// Rotations S with shape(S x) = shape(x) (the identity included): the
    /// rotation error of a pose is the smallest over them.
    std::vector<M3> symmetries;
    /// How the part rests in a bin, as a rotation part -> world (world z up):
    /// the templates cover rest tilted by +-tilt_a_deg about world x and
    /// +-tilt_b_deg about world y, then any rotation about the vertical.
    M3 rest;
    double tilt_a_deg = 20.0, tilt_b_deg = 20.0;

    /// Empty when usable: at least one primitive, positive finite sizes, orthonormal rotations.
    [[nodiscard]] std::string validate() const;
    /// Radius of a sphere around the part origin holding the whole part.
    [[nodiscard]] double radius() const;
};

/// The models of the virtual rig's bins: "flange-shaft" (the `bin` scene's
/// shaft with a square flange), "l-bracket", "t-bar".
const std::vector<PartModel>& builtin_models();
/// nullptr when no built-in model has that name.
const PartModel* find_builtin_model(std::string_view name);

/// Depth (camera z, mm) where the ray ((x - cx) / f, (y - cy) / f, 1) first
/// meets the part at `pose`; `normal`, when given, the outward unit normal of
/// the surface there (camera frame).
bool raycast(const PartModel& model, const Pose& pose, V3 ray, double& depth_mm, V3* normal = nullptr);

/// A plane parts rest on (a bin's floor), in the camera frame: the points p
/// with dot(normal, p) >= offset_mm are on or above it; `normal` is a unit
/// vector pointing away from the floor, toward the camera.
struct SupportPlane {
    V3 normal{0.0, 0.0, -1.0};
    double offset_mm = 0.0;
    /// Looking straight down at a floor `depth_mm` away along the optical axis.
    static SupportPlane at_depth(double depth_mm) { return {V3{0.0, 0.0, -1.0}, -depth_mm}; }
};

/// How far (mm) the part at `pose` reaches under `plane`: the largest
/// offset_mm - dot(normal, p) over its points (negative when it is all above).
double depth_under(const PartModel& model, const Pose& pose, const SupportPlane& plane);

/// The pose moved along the ray through its origin (so its image keeps its
/// place and only its scale changes) until the part no longer reaches under
/// `plane`: a part turned about its own centre through the floor, set back on
/// it. Unchanged when it is above the plane, or when the ray runs along it.
Pose rest_on(const PartModel& model, Pose pose, const SupportPlane& plane);

/// The smallest rotation error (degrees) between an estimate and the truth
/// over the model's symmetries.
double rotation_error_deg(const PartModel& model, const M3& estimate, const M3& truth);

/// One pixel of a rendered model's depth edges.
struct ModelEdgePoint {
    double x = 0.0, y = 0.0;   // pixel (the first pixel of the part, as the extractors mark edges)
    double nx = 0.0, ny = 0.0; // outward normal in the image (toward the farther side), unit
    V3 local;                  // the part point this pixel sees (part coordinates)
    V3 local_normal;           // a part-frame direction whose image is the outward normal
};

/// Renders the part alone at `pose` (nothing behind it) and returns its depth
/// edges: part pixels with a 4-neighbour off the part, or nearer by a step
/// that casts a shadow of at least one pixel from a ring of `ring_radius_mm`
/// (f r (1/Z - 1/Z') >= 1). Normals as the rig's ground truth: the 1/d^2
/// weighted mean direction to the farther pixels in the 5x5 window.
/// Returns the number of part pixels (the part's area).
int render_model_edges(const PartModel& model, const Pose& pose, const Intrinsics& cam, double ring_radius_mm,
                       std::vector<ModelEdgePoint>& out);

/// One pixel of a rendered model's surface.
struct ModelSurfacePoint {
    int x = 0, y = 0;
    double depth_mm = 0.0;
    V3 normal;            // outward unit normal (camera frame)
    double facing = 0.0;  // cosine between the normal and the direction to the camera (>= 0)
    bool interior = false; // every pixel 2 away (8 directions) is on the part too
};

/// Renders the part alone at `pose`: every pixel it covers, with its surface
/// normal. Returns the number of pixels.
int render_model_surface(const PartModel& model, const Pose& pose, const Intrinsics& cam, std::vector<ModelSurfacePoint>& out);

} // namespace rfcam::pose
