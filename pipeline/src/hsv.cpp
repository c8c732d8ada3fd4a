// SPDX-License-Identifier: MIT
// Scalar HSV conversion matching OpenCV's float path, and hue-saturation coordinates.
#include "rfcam/pipeline/hsv.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstdlib>
#include <numbers>

namespace rfcam {

Hsv rgb_to_hsv(float r, float g, float b) {
    const float v = std::max({r, g, b});
    float diff = v - std::min({r, g, b});
    const float s = diff / (std::abs(v) + FLT_EPSILON);
    diff = 60.0f / (diff + FLT_EPSILON);
    float h;
    if (v == r)
        h = (g - b) * diff;
    else if (v == g)
        h = (b - r) * diff + 120.0f;
    else
        h = (r - g) * diff + 240.0f;
    if (h < 0.0f) h += 360.0f;
    return {h, s, v};
}

HsPoint hs_point(const Hsv& c) {
    constexpr float kDegToRad = std::numbers::pi_v<float> / 180.0f;
    const float a = c.h * kDegToRad;
    return {c.s * std::cos(a), c.s * std::sin(a)};
}

void HsvPlanes::compute(ColorView image) {
    const int w = image.width, hgt = image.height;
    for (Plane<float>* p : {&h, &s, &v, &x, &y})
        if (p->width() != w || p->height() != hgt) p->resize(w, hgt);
    constexpr float kScale = 1.0f / 255.0f;
    for (int yy = 0; yy < hgt; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
            std::uint8_t r8, g8, b8;
            image.rgb(xx, yy, r8, g8, b8);
            const Hsv c = rgb_to_hsv(r8 * kScale, g8 * kScale, b8 * kScale);
            const HsPoint q = hs_point(c);
            h.at(xx, yy) = c.h;
            s.at(xx, yy) = c.s;
            v.at(xx, yy) = c.v;
            x.at(xx, yy) = q.x;
            y.at(xx, yy) = q.y;
        }
    }
}

} // namespace rfcam
