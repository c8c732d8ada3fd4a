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

HsPoint hexagon_point(float r, float g, float b) {
    const float v = std::max({r, g, b});
    if (v == 0.0f) return {0.0f, 0.0f};
    const float a = r - (g + b) * 0.5f;
    const float c = 0.8660254f * (g - b);
    const float inv = 1.0f / v;
    return {a * inv, c * inv};
}

bool hexagon_hue_within(float x, float y, float hue_x, float hue_y, float cos_tol) {
    const float dot = x * hue_x + y * hue_y;
    const float n2 = x * x + y * y;
    const float bound = (cos_tol * cos_tol) * n2;
    if (cos_tol >= 0.0f) return dot > 0.0f && dot * dot > bound;
    return dot > 0.0f || dot * dot < bound;
}

void HsvPlanes::compute(ColorView image, HsPlane model) {
    const int w = image.width, hgt = image.height;
    for (Plane<float>* p : {&h, &s, &v, &x, &y})
        if (p->width() != w || p->height() != hgt) p->resize(w, hgt);
    if (model == HsPlane::Hexagon) {
        for (int yy = 0; yy < hgt; ++yy) {
            for (int xx = 0; xx < w; ++xx) {
                std::uint8_t r8, g8, b8;
                image.rgb(xx, yy, r8, g8, b8);
                const HsPoint q = hexagon_point(r8, g8, b8);
                x.at(xx, yy) = q.x;
                y.at(xx, yy) = q.y;
                s.at(xx, yy) = std::sqrt(q.x * q.x + q.y * q.y);
            }
        }
        return;
    }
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
