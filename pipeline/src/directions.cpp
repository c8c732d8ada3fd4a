// SPDX-License-Identifier: MIT
// Traversal directions: normals, labels and expected shadow hues from the rig.
#include "directions.hpp"

namespace rfcam::detail {

namespace {
Direction make_direction(Vec2 n, int label, double shadow_hue_deg) {
    const Vec2 h = direction_of(shadow_hue_deg);
    return {n, static_cast<std::uint8_t>(label), shadow_hue_deg, static_cast<float>(h.x),
            static_cast<float>(h.y)};
}
} // namespace

std::vector<Direction> led_directions(const Rig& rig) {
    std::vector<Direction> d;
    for (int j = 0; j < rig.size(); ++j) {
        const Vec2 n = direction_of(rig.leds[static_cast<std::size_t>(j)].angle_deg);
        d.push_back(make_direction(n, j + 1, rig.shadow_hue_deg(n)));
    }
    return d;
}

std::vector<Direction> flash_directions(const Rig& rig) {
    std::vector<Direction> d;
    for (int i = 0; i < rig.size(); ++i) {
        const double a = wrap_deg(rig.leds[static_cast<std::size_t>(i)].angle_deg + 180.0);
        const Vec2 n = direction_of(a);
        d.push_back(make_direction(n, rig.nearest_led(a) + 1, rig.shadow_hue_deg(n)));
    }
    return d;
}

} // namespace rfcam::detail
