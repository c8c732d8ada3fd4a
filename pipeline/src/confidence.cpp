// SPDX-License-Identifier: MIT
// Shadow confidence maps of the reference extractor.
#include "rfcam/pipeline/confidence.hpp"

#include <cmath>

namespace rfcam {

void single_shot_confidence(const HsvPlanes& m1, FloatView out) {
    for (int y = 0; y < out.height; ++y)
        for (int x = 0; x < out.width; ++x) out.at(x, y) = m1.s.at(x, y);
}
// With HsPlane::Hexagon, s is the hexagon saturation: the same call serves both models.

void two_shot_confidence(const HsvPlanes& m1, const HsvPlanes& m2, FloatView out) {
    if (m1.model == HsPlane::Hexagon) {
        for (int y = 0; y < out.height; ++y)
            for (int x = 0; x < out.width; ++x)
                out.at(x, y) = hexagon_distance({m1.x.at(x, y), m1.y.at(x, y), m1.v.at(x, y)},
                                                {m2.x.at(x, y), m2.y.at(x, y), m2.v.at(x, y)});
        return;
    }
    for (int y = 0; y < out.height; ++y) {
        for (int x = 0; x < out.width; ++x) {
            const float dx = m1.x.at(x, y) - m2.x.at(x, y);
            const float dy = m1.y.at(x, y) - m2.y.at(x, y);
            out.at(x, y) = std::sqrt(dx * dx + dy * dy);
        }
    }
}

} // namespace rfcam
