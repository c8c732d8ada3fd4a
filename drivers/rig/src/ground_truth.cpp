// SPDX-License-Identifier: MIT
// Shadow masks by the depth-map rule, and ground-truth depth edges with their orientation.
#include "rfcam/rig/ground_truth.hpp"

#include "sim_math.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rfcam::sim {

void fr_inverse_depth(const Scene& scene, double radius_mm, Plane<float>& out) {
    const int w = scene.width(), h = scene.height();
    out.resize(w, h);
    const double fr = scene.camera.focal_px * radius_mm;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) out.at(x, y) = static_cast<float>(fr / scene.depth_mm.at(x, y));
}

void shadow_mask(const Plane<float>& g, Vec2 u, Plane<std::uint8_t>& out) {
    // In units of f*r/Z (pixels), the ray from p toward the LED has
    // G = g(p) + s at offset s along u, so p is in shadow when some q further
    // along u has g(q) - t(q) > g(p) - t(p), t = position along u. Walking
    // each digital line parallel to u from its +u end, a running maximum of
    // g - t answers that for every pixel in one pass.
    const int w = g.width(), h = g.height();
    out.resize(w, h, 0);
    const bool major_x = std::abs(u.x) >= std::abs(u.y);
    const int na = major_x ? w : h, nb = major_x ? h : w;
    const double ua = major_x ? u.x : u.y, ub = major_x ? u.y : u.x;
    const int sa = ua >= 0.0 ? 1 : -1;
    const double m = ub / std::abs(ua); // minor-axis change per major step along +u
    const int a0 = sa > 0 ? na - 1 : 0;
    // Line c passes through minor coordinate c - m*j at major step j.
    const double mj_lo = std::min(0.0, -m * (na - 1)), mj_hi = std::max(0.0, -m * (na - 1));
    const int c_lo = static_cast<int>(std::floor(-mj_hi)) - 1;
    const int c_hi = nb + static_cast<int>(std::ceil(-mj_lo)) + 1;
    constexpr double kEps = 1e-3; // pixels: ties (flat surfaces) are lit
    for (int c = c_lo; c <= c_hi; ++c) {
        double best = -std::numeric_limits<double>::infinity();
        for (int j = 0; j < na; ++j) {
            const int b = static_cast<int>(std::floor(c - m * j + 0.5));
            if (b < 0 || b >= nb) continue;
            const int a = a0 - sa * j;
            const int x = major_x ? a : b, y = major_x ? b : a;
            const double gp = static_cast<double>(g.at(x, y)) - (x * u.x + y * u.y);
            out.at(x, y) = best > gp + kEps ? 1 : 0;
            best = std::max(best, gp);
        }
    }
}

std::string compute_ground_truth(const Scene& scene, const RingModel& ring, GroundTruth& out) {
    if (auto e = scene.validate(); !e.empty()) return e;
    if (auto e = ring.validate(); !e.empty()) return e;
    const int w = scene.width(), h = scene.height(), n = ring.rig.size();
    Plane<float> g;
    fr_inverse_depth(scene, ring.radius_mm, g);
    out.shadows.resize(static_cast<std::size_t>(n));
    std::vector<Vec2> u(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
        u[static_cast<std::size_t>(i)] = direction_of(ring.rig.leds[static_cast<std::size_t>(i)].angle_deg);
        shadow_mask(g, u[static_cast<std::size_t>(i)], out.shadows[static_cast<std::size_t>(i)]);
    }
    out.edges.resize(w, h, 0);
    out.labels.resize(w, h, 0);
    out.normal_deg.resize(w, h, -1.0f);
    out.shadow_width_px.resize(w, h, 0.0f);

    constexpr int kR = 2; // normal window radius
    for (int y = 1; y < h - 1; ++y) {
        for (int x = 1; x < w - 1; ++x) {
            const float gp = g.at(x, y);
            // Contour test on 4-neighbours (a thin, 8-connected contour);
            // the jump is the step of f*r/Z, i.e. the shadow length in pixels.
            const float jump = std::max({gp - g.at(x - 1, y), gp - g.at(x + 1, y), gp - g.at(x, y - 1),
                                         gp - g.at(x, y + 1)});
            if (jump < 1.0f) continue;
            // Outward normal: toward the far pixels nearby, nearer ones weighing more.
            double nx = 0.0, ny = 0.0;
            int far_count = 0;
            for (int dy = -kR; dy <= kR; ++dy) {
                for (int dx = -kR; dx <= kR; ++dx) {
                    const int qx = x + dx, qy = y + dy;
                    if ((dx == 0 && dy == 0) || qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                    if (gp - g.at(qx, qy) < 0.5f * jump) continue;
                    const double d2 = dx * dx + dy * dy;
                    nx += dx / d2;
                    ny += dy / d2;
                    ++far_count;
                }
            }
            double len = std::hypot(nx, ny);
            if (len < 0.1 * far_count) {
                // Far on both sides (a structure ~1 px thin): take the biggest 4-neighbour step.
                constexpr int kDx[4] = {1, 0, -1, 0}, kDy[4] = {0, 1, 0, -1};
                float best = -1.0f;
                for (int k = 0; k < 4; ++k)
                    if (gp - g.at(x + kDx[k], y + kDy[k]) > best) {
                        best = gp - g.at(x + kDx[k], y + kDy[k]);
                        nx = kDx[k], ny = kDy[k];
                    }
                len = std::hypot(nx, ny);
            }
            nx /= len, ny /= len;
            // The widest shadow across the edge: LEDs on the object's side cast it.
            double width = 0.0;
            for (const Vec2& ui : u) width = std::max(width, jump * -(ui.x * nx + ui.y * ny));
            if (width < 1.0) continue;
            const double angle = angle_of({nx, ny});
            out.edges.at(x, y) = 255;
            out.labels.at(x, y) = static_cast<std::uint8_t>(ring.rig.nearest_led(angle) + 1);
            out.normal_deg.at(x, y) = static_cast<float>(angle);
            out.shadow_width_px.at(x, y) = static_cast<float>(width);
        }
    }
    return {};
}

} // namespace rfcam::sim
