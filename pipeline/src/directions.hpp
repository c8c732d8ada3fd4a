// SPDX-License-Identifier: MIT
// Traversal directions of the extractors (shared by the reference and the fast path).
#pragma once

#include "rfcam/pipeline/rig.hpp"

#include <cstdint>
#include <vector>

namespace rfcam::detail {

/// One traversal direction: the outward normal of the edges it finds, the
/// label it gives them, and the shadow hue expected on their shadow side.
struct Direction {
    Vec2 normal;
    std::uint8_t label = 0;
    double shadow_hue_deg = 0.0;      // in M1; M2's is +180
    float hue_x = 0.0f, hue_y = 0.0f; // unit vector of shadow_hue_deg (M2: negated)
};

/// Directions of the rainbow methods: one per LED j, normal u_j, label j+1.
std::vector<Direction> led_directions(const Rig& rig);

/// Directions of the per-flash baselines: flash i's shadow lies on the side
/// of objects away from LED i, so its edges have normal -u_i; they are
/// labelled with the LED nearest to that normal.
std::vector<Direction> flash_directions(const Rig& rig);

/// The traversal step (traversal_step(normal)) of each label of `dirs`, at
/// index label - 1 (ChainTest's table).
std::vector<Vec2> label_steps(const std::vector<Direction>& dirs);

} // namespace rfcam::detail
