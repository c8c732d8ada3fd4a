// SPDX-License-Identifier: MIT
// Traversal directions: normals, labels and expected shadow hues from the rig.
#include "directions.hpp"

#include "rfcam/pipeline/directional.hpp"

#include <cmath>

namespace rfcam::detail {

namespace {

/// The unit vector at angle_deg, exactly symmetric: opposite angles give
/// exactly negated vectors, and components within 1e-12 of 0 or +-1 are
/// snapped (cos 90 is 6e-17). Opposite ring directions then project the
/// gradient to exactly opposite values, which the fast path relies on.
Vec2 ring_direction(double angle_deg) {
    const double a = wrap_deg(angle_deg);
    if (a >= 180.0) {
        const Vec2 v = ring_direction(a - 180.0);
        return {-v.x, -v.y};
    }
    auto snap = [](double v) {
        const double r = std::round(v);
        return std::abs(v - r) < 1e-12 ? r : v;
    };
    const Vec2 v = direction_of(a);
    return {snap(v.x), snap(v.y)};
}

Direction make_direction(Vec2 n, int label, double shadow_hue_deg) {
    // Snapped like the normals: a shadow hue of 90 degrees up to rounding
    // tests exactly the b component.
    const Vec2 h = ring_direction(shadow_hue_deg);
    return {n, static_cast<std::uint8_t>(label), shadow_hue_deg, static_cast<float>(h.x),
            static_cast<float>(h.y)};
}
} // namespace

std::vector<Direction> led_directions(const Rig& rig) {
    std::vector<Direction> d;
    for (int j = 0; j < rig.size(); ++j) {
        const Vec2 n = ring_direction(rig.leds[static_cast<std::size_t>(j)].angle_deg);
        d.push_back(make_direction(n, j + 1, rig.shadow_hue_deg(n)));
    }
    return d;
}

std::vector<Direction> flash_directions(const Rig& rig) {
    std::vector<Direction> d;
    for (int i = 0; i < rig.size(); ++i) {
        const double a = wrap_deg(rig.leds[static_cast<std::size_t>(i)].angle_deg + 180.0);
        const Vec2 n = ring_direction(a);
        d.push_back(make_direction(n, rig.nearest_led(a) + 1, rig.shadow_hue_deg(n)));
    }
    return d;
}

std::vector<Vec2> label_steps(const std::vector<Direction>& dirs) {
    std::vector<Vec2> steps;
    for (const Direction& d : dirs) {
        if (d.label > steps.size()) steps.resize(d.label);
        steps[d.label - 1u] = traversal_step(d.normal);
    }
    return steps;
}

} // namespace rfcam::detail
