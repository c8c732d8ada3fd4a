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

Chroma hexagon_chroma(float r, float g, float b, float floor) {
    return {r - (g + b) * 0.5f, 0.8660254f * (g - b), std::max(std::max({r, g, b}), floor)};
}

float hexagon_distance(const Chroma& c1, const Chroma& c2) {
    const float inv = 1.0f / (c1.v * c2.v);
    const float ex = c1.a * c2.v - c2.a * c1.v;
    const float ey = c1.b * c2.v - c2.b * c1.v;
    return std::sqrt(ex * ex + ey * ey) * inv;
}

float hexagon_saturation(const Chroma& c) { return std::sqrt(c.a * c.a + c.b * c.b) / c.v; }

bool hexagon_hue_within(float a, float b, float hue_x, float hue_y, float cos_tol) {
    const float dot = a * hue_x + b * hue_y;
    const float n2 = a * a + b * b;
    const float bound = (cos_tol * cos_tol) * n2;
    if (cos_tol >= 0.0f) return dot > 0.0f && dot * dot > bound;
    return dot > 0.0f || dot * dot < bound;
}

void HsvPlanes::compute(ColorView image, HsPlane m, float dark_floor) {
    dark_floor = std::max(dark_floor, 1.0f);
    const int w = image.width, hgt = image.height;
    for (Plane<float>* p : {&h, &s, &v, &x, &y})
        if (p->width() != w || p->height() != hgt) p->resize(w, hgt);
    model = m;
    if (m == HsPlane::Hexagon) {
        for (int yy = 0; yy < hgt; ++yy) {
            for (int xx = 0; xx < w; ++xx) {
                std::uint8_t r8, g8, b8;
                image.rgb(xx, yy, r8, g8, b8);
                const Chroma c = hexagon_chroma(r8, g8, b8, dark_floor);
                x.at(xx, yy) = c.a;
                y.at(xx, yy) = c.b;
                v.at(xx, yy) = c.v;
                s.at(xx, yy) = hexagon_saturation(c);
            }
        }
        return;
    }
    constexpr float kScale = 1.0f / 255.0f;
    const float floor = dark_floor * kScale;
    for (int yy = 0; yy < hgt; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
            std::uint8_t r8, g8, b8;
            image.rgb(xx, yy, r8, g8, b8);
            Hsv c = rgb_to_hsv(r8 * kScale, g8 * kScale, b8 * kScale);
            // Saturation over max(V, floor): the hue stays OpenCV's, S shrinks in the dark.
            if (c.v < floor) c.s = c.s * c.v / floor;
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
