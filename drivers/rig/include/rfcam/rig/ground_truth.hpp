// SPDX-License-Identifier: MIT
// Ground truth of a virtual-rig scene: shadow masks per LED, depth edges and their orientation.
//
// Depth edges are occluding-contour pixels: pixels on the NEAR side of a depth
// discontinuity (a 4-neighbour is farther) that is large enough to cast a
// shadow at least one pixel wide, measured across the edge, for some LED:
//     f * r * (1/Z(p) - 1/Z(q)) * max_i(-u_i . n) >= 1 px,
// where n is the contour's outward normal (from the edge pixel across the
// discontinuity, toward the far side) and u_i LED i's image direction. The
// label is 1 + the LED nearest to n (Rig::nearest_led), the convention of
// every extractor: the label's LED lies on the shadow side.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/rig/renderer.hpp"
#include "rfcam/rig/scene.hpp"

#include <vector>

namespace rfcam::sim {

struct GroundTruth {
    Plane<std::uint8_t> edges;     // 255 on depth edges, 0 elsewhere
    Plane<std::uint8_t> labels;    // 0, or 1 + nearest LED to the outward normal
    Plane<float> normal_deg;       // outward normal angle (image axes) on edges, -1 elsewhere
    Plane<float> shadow_width_px;  // on edges: the widest LED shadow across the edge
    std::vector<Plane<std::uint8_t>> shadows; // per LED: 1 in its shadow
};

/// Per-LED shadow mask by the depth-map rule (1/z(s) = 1/Z(p) + s/(f*r)): out
/// is 1 where the scene is nearer than the ray toward the LED somewhere.
/// `fr_inv_depth` holds f*r/Z per pixel (pixels); `u` is the LED direction.
/// O(pixels): each pixel is visited once along digital lines parallel to u.
void shadow_mask(const Plane<float>& fr_inv_depth, Vec2 u, Plane<std::uint8_t>& out);

/// f * r / Z for every pixel of the scene.
void fr_inverse_depth(const Scene& scene, double radius_mm, Plane<float>& out);

/// Computes shadows, edges, labels and normals. Returns an empty string on
/// success, otherwise what is wrong with the inputs.
std::string compute_ground_truth(const Scene& scene, const RingModel& ring, GroundTruth& out);

} // namespace rfcam::sim
