// SPDX-License-Identifier: MIT
// Edge-map visualisation: dimmed frame, edges in their LED's color.
#include "edge_vis.hpp"

#include <algorithm>
#include <array>
#include <cmath>

namespace rfcam {

void hue_to_rgb(double hue_deg, std::uint8_t rgb[3]) {
    const double h = wrap_deg(hue_deg) / 60.0;
    const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
    double r = 0, g = 0, b = 0;
    switch (static_cast<int>(h)) {
    case 0: r = 1, g = x; break;
    case 1: r = x, g = 1; break;
    case 2: g = 1, b = x; break;
    case 3: g = x, b = 1; break;
    case 4: r = x, b = 1; break;
    default: r = 1, b = x; break;
    }
    rgb[0] = static_cast<std::uint8_t>(std::lround(r * 255));
    rgb[1] = static_cast<std::uint8_t>(std::lround(g * 255));
    rgb[2] = static_cast<std::uint8_t>(std::lround(b * 255));
}

ColorImage render_edges(ColorView background, ConstByteView labels, const Rig& rig, float dim, bool dilate) {
    ColorImage out(labels.width, labels.height);
    std::vector<std::array<std::uint8_t, 3>> colors(256, {255, 255, 255});
    for (int i = 0; i < rig.size() && i < 254; ++i)
        hue_to_rgb(rig.leds[static_cast<std::size_t>(i)].hue_deg, colors[static_cast<std::size_t>(i + 1)].data());
    for (int y = 0; y < labels.height; ++y) {
        for (int x = 0; x < labels.width; ++x) {
            std::uint8_t* p = out.at(x, y);
            const std::uint8_t l = labels.at(x, y);
            if (l != 0) {
                std::copy_n(colors[l].data(), 3, p);
            } else if (!background.empty()) {
                std::uint8_t c[3];
                background.rgb(x, y, c[0], c[1], c[2]);
                for (int k = 0; k < 3; ++k) p[k] = static_cast<std::uint8_t>(std::lround(c[k] * dim));
            } else {
                p[0] = p[1] = p[2] = 0;
            }
        }
    }
    if (!dilate) return out;
    // Widen each edge by one pixel into non-edge 4-neighbours, as the paper's figures do.
    const ColorImage thin = out;
    for (int y = 0; y < labels.height; ++y) {
        for (int x = 0; x < labels.width; ++x) {
            const std::uint8_t l = labels.at(x, y);
            if (l == 0) continue;
            const int nb[4][2] = {{x + 1, y}, {x - 1, y}, {x, y + 1}, {x, y - 1}};
            for (const auto& q : nb) {
                if (!labels.contains(q[0], q[1]) || labels.at(q[0], q[1]) != 0) continue;
                std::copy_n(thin.pixels.data() + (static_cast<std::size_t>(y) * labels.width + x) * 3, 3,
                            out.at(q[0], q[1]));
            }
        }
    }
    return out;
}

Plane<std::uint8_t> confidence_to_gray(ConstFloatView confidence, float full_scale) {
    Plane<std::uint8_t> g(confidence.width, confidence.height);
    for (int y = 0; y < confidence.height; ++y)
        for (int x = 0; x < confidence.width; ++x)
            g.at(x, y) = static_cast<std::uint8_t>(
                std::lround(std::clamp(confidence.at(x, y) / full_scale, 0.0f, 1.0f) * 255.0f));
    return g;
}

} // namespace rfcam
