// SPDX-License-Identifier: MIT
// Direction-aligned Sobel and non-maximum suppression of the reference extractor.
#include "rfcam/pipeline/directional.hpp"

#include <algorithm>
#include <cmath>

namespace rfcam {

void sobel(ConstFloatView in, FloatView gx, FloatView gy) {
    const int w = in.width, h = in.height;
    auto px = [&](int x, int y) {
        return in.at(std::clamp(x, 0, w - 1), std::clamp(y, 0, h - 1));
    };
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const float a = px(x - 1, y - 1), b = px(x, y - 1), c = px(x + 1, y - 1);
            const float d = px(x - 1, y), f = px(x + 1, y);
            const float g = px(x - 1, y + 1), hh = px(x, y + 1), i = px(x + 1, y + 1);
            gx.at(x, y) = ((c + 2.0f * f + i) - (a + 2.0f * d + g)) * 0.25f;
            gy.at(x, y) = ((g + 2.0f * hh + i) - (a + 2.0f * b + c)) * 0.25f;
        }
    }
}

Vec2 traversal_step(Vec2 n) {
    const double m = std::max(std::abs(n.x), std::abs(n.y));
    // Snap components that are integers up to rounding (cos 135 / sin 135 is
    // -0.9999999999999998), so ring directions sample exact neighbours.
    auto snap = [](double v) {
        const double r = std::round(v);
        return std::abs(v - r) < 1e-9 ? r : v;
    };
    return {snap(n.x / m), snap(n.y / m)};
}

namespace {

/// Bilinear sample of `m` at a fractional position; 0 outside the image.
float sample(ConstFloatView m, double x, double y) {
    const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
    const float fx = static_cast<float>(x - x0), fy = static_cast<float>(y - y0);
    auto at = [&](int xx, int yy) { return m.contains(xx, yy) ? m.at(xx, yy) : 0.0f; };
    const float top = at(x0, y0) + fx * (at(x0 + 1, y0) - at(x0, y0));
    const float bot = at(x0, y0 + 1) + fx * (at(x0 + 1, y0 + 1) - at(x0, y0 + 1));
    return top + fy * (bot - top);
}

} // namespace

void directional_nms(ConstFloatView gx, ConstFloatView gy, Vec2 n, FloatView scratch, FloatView out) {
    const int w = gx.width, h = gx.height;
    const float nx = static_cast<float>(n.x), ny = static_cast<float>(n.y);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) scratch.at(x, y) = nx * gx.at(x, y) + ny * gy.at(x, y);
    const Vec2 s = traversal_step(n);
    const ConstFloatView m = scratch;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            float r = 0.0f;
            if (x > 0 && y > 0 && x < w - 1 && y < h - 1) {
                const float c = m.at(x, y);
                if (c > 0.0f) {
                    const float shadow_side = sample(m, x + s.x, y + s.y);
                    const float object_side = sample(m, x - s.x, y - s.y);
                    if (c >= shadow_side && c > object_side) r = c;
                }
            }
            out.at(x, y) = r;
        }
    }
}

void gradient_nms(ConstFloatView gx, ConstFloatView gy, ByteView out) {
    const int w = gx.width, h = gx.height;
    auto mag = [&](int x, int y) { return gx.at(x, y) * gx.at(x, y) + gy.at(x, y) * gy.at(x, y); };
    constexpr float kTan22 = 0.41421356f;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            std::uint8_t keep = 0;
            if (x > 0 && y > 0 && x < w - 1 && y < h - 1) {
                const float ex = gx.at(x, y), ey = gy.at(x, y);
                const float ax = std::abs(ex), ay = std::abs(ey);
                // Step toward the shadow side (the confidence rises along +g).
                int sx, sy;
                if (ay <= ax * kTan22) {
                    sx = ex > 0.0f ? 1 : -1, sy = 0;
                } else if (ax <= ay * kTan22) {
                    sx = 0, sy = ey > 0.0f ? 1 : -1;
                } else {
                    sx = ex > 0.0f ? 1 : -1, sy = ey > 0.0f ? 1 : -1;
                }
                const float c = mag(x, y);
                keep = c > 0.0f && c >= mag(x + sx, y + sy) && c > mag(x - sx, y - sy);
            }
            out.at(x, y) = keep;
        }
    }
}

bool step_pixel(int width, int height, int x, int y, Vec2 step, int i, int& qx, int& qy) {
    qx = x + static_cast<int>(std::lround(step.x * i));
    qy = y + static_cast<int>(std::lround(step.y * i));
    return qx >= 0 && qy >= 0 && qx < width && qy < height;
}

} // namespace rfcam
