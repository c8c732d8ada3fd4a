// SPDX-License-Identifier: MIT
// Scalar HSV conversion matching OpenCV's float path, and hue-saturation coordinates.
#include "rfcam/pipeline/hsv.hpp"

#include <algorithm>
#include <cfloat>
#include <cmath>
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
    if (cos_tol == 0.0f) return dot > 0.0f; // within 90 degrees
    const float n2 = a * a + b * b;
    const float bound = (cos_tol * cos_tol) * n2;
    if (cos_tol >= 0.0f) return dot > 0.0f && dot * dot > bound;
    return dot > 0.0f || dot * dot < bound;
}

NoiseAware NoiseAware::from(const TwoShotParams& p) {
    NoiseAware k;
    for (std::size_t c = 0; c < 3; ++c) {
        k.k0[c] = 2.0f * p.noise.c0[c];
        k.k1[c] = p.noise.c1[c];
        k.k2[c] = 0.5f * p.noise.c2[c];
    }
    k.vfloor = 2.0f * p.noise.floor;
    k.shrink2 = p.shrink * p.shrink;
    k.sig2 = p.significance * p.significance;
    k.lines = p.line_pooling;
    const PoolingRatios& r = p.noise.pooling;
    for (std::size_t c = 0; c < 3; ++c) {
        k.sharp_ratio[c] = r.sharp[c];
        k.line_ratio[0][c] = r.line[c];
        k.line_ratio[1][c] = r.diagonal[c];
    }
    k.correlated = !r.independent();
    return k;
}

LightChroma light_chroma(const float m1[3], const float m2[3], const NoiseAware& k) {
    float s[3], d[3], var[3], den[3];
    bool clip[3];
    for (int c = 0; c < 3; ++c) {
        s[c] = m1[c] + m2[c];
        d[c] = m1[c] - m2[c];
        var[c] = std::max(k.k0[c] + s[c] * k.k1[c] + (s[c] * s[c] + d[c] * d[c]) * k.k2[c], k.vfloor);
        den[c] = s[c] * s[c] + k.shrink2 * var[c];
        clip[c] = std::max(m1[c], m2[c]) >= 255.0f;
    }
    const float gb = den[1] * den[2], rb = den[0] * den[2], rg = den[0] * den[1];
    const float inv = 1.0f / (den[0] * gb);
    float q[3] = {s[0] * gb * inv, s[1] * rb * inv, s[2] * rg * inv};
    float r[3], rv[3];
    for (int c = 0; c < 3; ++c) {
        if (clip[c]) q[c] = 0.0f;
        r[c] = d[c] * q[c];
        rv[c] = (var[c] * q[c]) * q[c];
    }
    LightChroma out;
    out.a = r[0] - (r[1] + r[2]) * 0.5f;
    out.b = 0.8660254f * (r[1] - r[2]);
    for (int c = 0; c < 3; ++c) out.rv[c] = rv[c];
    return out;
}

namespace {

/// n and q of a chroma's margin (light_sharper()), det > 0 in `valid`.
struct MarginParts {
    float n, q;
    bool valid;
};
MarginParts margin_parts(float a, float b, const float s[3], float t) {
    const float c2 = a * a + b * b;
    const float u1 = 0.8660254f * a + 0.5f * b, u2 = 0.8660254f * a - 0.5f * b;
    const float q = (s[0] * (b * b) + s[1] * (u1 * u1)) + s[2] * (u2 * u2);
    const float x = s[0] * (s[1] + s[2]) + s[1] * s[2]; // det(S) / 0.75
    return {c2 * (q - (0.75f * t) * x), q, x > 0.0f};
}

} // namespace

float light_margin(float a, float b, const float p[3], const NoiseAware& k) {
    const MarginParts m = margin_parts(a, b, p, 2.0f * k.sig2);
    return m.valid && m.q > 0.0f ? m.n / m.q : 0.0f;
}

LightEstimate light_sharper(float sa, float sb, const float sv[3], float ac, float bc, const float vc[3],
                            const NoiseAware& k, const LightLines* lines) {
    const float a = sa * (1.0f / 16.0f), b = sb * (1.0f / 16.0f);
    const float as = (sa + kSharpCentre * ac) * kSharpNorm, bs = (sb + kSharpCentre * bc) * kSharpNorm;
    float ss[3];
    for (int c = 0; c < 3; ++c) ss[c] = (sv[c] + kSharpVarCentre * vc[c]) * k.sharp_ratio[c];
    const float two_sig2 = 2.0f * k.sig2;
    const MarginParts mb = margin_parts(a, b, sv, two_sig2 * (1.0f / 256.0f));
    const MarginParts ms = margin_parts(as, bs, ss, two_sig2 * kSharpNorm2);
    const bool sig = mb.valid && mb.n > 0.0f;
    const float n = sig ? mb.n : 0.0f, q = sig ? mb.q : 1.0f;
    const bool sharp = ms.valid && ms.n * q > n * ms.q;
    LightEstimate out;
    float bn = sharp ? ms.n : n, bq = sharp ? ms.q : q;
    if (sharp) out.a = as, out.b = bs;
    else if (sig) out.a = a, out.b = b;
    if (lines && k.lines) {
        // The line whose chroma sum is the longest (ties: the earlier), then its margin.
        int best = 0;
        float best_c2 = lines->la[0] * lines->la[0] + lines->lb[0] * lines->lb[0];
        for (int i = 1; i < 4; ++i) {
            const float c2 = lines->la[i] * lines->la[i] + lines->lb[i] * lines->lb[i];
            if (c2 > best_c2) best_c2 = c2, best = i;
        }
        const float la = lines->la[best] * kLineNorm, lb = lines->lb[best] * kLineNorm;
        // Its channels' variances times the ratio of its orientation (rows and columns, or diagonals).
        float lv[3];
        for (int c = 0; c < 3; ++c) lv[c] = lines->lv[best][c] * k.line_ratio[best / 2][c];
        const MarginParts ml = margin_parts(la, lb, lv, (2.0f * k.line_sig2()) * kLineNorm2);
        if (ml.valid && ml.n * bq > bn * ml.q) bn = ml.n, bq = ml.q, out.a = la, out.b = lb;
    }
    out.confidence = std::sqrt(bn / bq);
    return out;
}

namespace {

/// Fills pixel (x, y) of the planes from 8-bit-scaled channel values.
void set_pixel(HsvPlanes& p, int x, int y, float r, float g, float b, HsPlane m, float dark_floor) {
    if (m == HsPlane::Hexagon) {
        const Chroma c = hexagon_chroma(r, g, b, dark_floor);
        p.x.at(x, y) = c.a;
        p.y.at(x, y) = c.b;
        p.v.at(x, y) = c.v;
        p.s.at(x, y) = hexagon_saturation(c);
        return;
    }
    constexpr float kScale = 1.0f / 255.0f;
    const float floor = dark_floor * kScale;
    Hsv c = rgb_to_hsv(r * kScale, g * kScale, b * kScale);
    // Saturation over max(V, floor): the hue stays OpenCV's, S shrinks in the dark.
    if (c.v < floor) c.s = c.s * c.v / floor;
    const HsPoint q = hs_point(c);
    p.h.at(x, y) = c.h;
    p.s.at(x, y) = c.s;
    p.v.at(x, y) = c.v;
    p.x.at(x, y) = q.x;
    p.y.at(x, y) = q.y;
}

} // namespace

void HsvPlanes::compute_normalized(ColorView image, ColorView other, HsPlane m, float dark_floor) {
    const int w = image.width, hgt = image.height;
    for (Plane<float>* p : {&h, &s, &v, &x, &y})
        if (p->width() != w || p->height() != hgt) p->resize(w, hgt);
    model = m;
    dark_floor = std::max(dark_floor, 1.0f);
    for (int yy = 0; yy < hgt; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
            std::uint8_t a[3], b[3];
            image.rgb(xx, yy, a[0], a[1], a[2]);
            other.rgb(xx, yy, b[0], b[1], b[2]);
            float n[3];
            // inv is symmetric in the two images, so M1's and M2's planes
            // share it (the fast path computes it once per pixel).
            for (int c = 0; c < 3; ++c)
                n[c] = static_cast<float>(a[c]) *
                       (255.0f / std::max(static_cast<float>(a[c]) + static_cast<float>(b[c]), kNormalizeFloor));
            set_pixel(*this, xx, yy, n[0], n[1], n[2], m, dark_floor);
        }
    }
}

void HsvPlanes::compute(ColorView image, HsPlane m, float dark_floor) {
    dark_floor = std::max(dark_floor, 1.0f);
    const int w = image.width, hgt = image.height;
    for (Plane<float>* p : {&h, &s, &v, &x, &y})
        if (p->width() != w || p->height() != hgt) p->resize(w, hgt);
    model = m;
    for (int yy = 0; yy < hgt; ++yy) {
        for (int xx = 0; xx < w; ++xx) {
            std::uint8_t r8, g8, b8;
            image.rgb(xx, yy, r8, g8, b8);
            set_pixel(*this, xx, yy, r8, g8, b8, m, dark_floor);
        }
    }
}

} // namespace rfcam
