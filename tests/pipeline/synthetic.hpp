// SPDX-License-Identifier: MIT
// Hand-built test scenes with exactly known depth edges: a convex polygon
// (the occluder, fronto-parallel) in front of a background plane, lit by an
// ideal ring. Shadows follow the physics of lights in the lens plane: a
// background pixel p is hidden from LED i when p + s* u_i lies inside the
// polygon, with s* = f r (1/Z_object - 1/Z_background) the shadow width.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <cmath>
#include <cstdint>
#include <vector>

namespace rfcam::test {

/// RGB in [0, 1] of a saturated hue (degrees).
inline void saturated(double hue_deg, double rgb[3]) {
    const double h = wrap_deg(hue_deg) / 60.0;
    const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
    const int k = static_cast<int>(h);
    const double t[6][3] = {{1, x, 0}, {x, 1, 0}, {0, 1, x}, {0, x, 1}, {x, 0, 1}, {1, 0, x}};
    for (int c = 0; c < 3; ++c) rgb[c] = t[k % 6][c];
}

struct Polygon {
    std::vector<Vec2> v; // counter-clockwise in image axes (y down): outward normals computed from it

    /// Regular polygon with `n` sides whose first side's outward normal is at angle `first_normal_deg`.
    static Polygon regular(Vec2 center, double radius, int n, double first_normal_deg) {
        Polygon p;
        const double half = 180.0 / n;
        for (int i = 0; i < n; ++i) {
            const double a = first_normal_deg - half + 360.0 * i / n;
            const Vec2 d = direction_of(a);
            p.v.push_back({center.x + radius / std::cos(half * 3.14159265358979 / 180.0) * d.x,
                           center.y + radius / std::cos(half * 3.14159265358979 / 180.0) * d.y});
        }
        return p;
    }
    /// Signed distance-like test: inside when on the inner side of every edge.
    [[nodiscard]] bool contains(double x, double y) const {
        for (std::size_t i = 0; i < v.size(); ++i) {
            const Vec2 a = v[i], b = v[(i + 1) % v.size()];
            // Outward normal of edge a->b for vertices ordered with increasing angle in image axes.
            const double nx = b.y - a.y, ny = -(b.x - a.x);
            if ((x - a.x) * nx + (y - a.y) * ny > 0) return false;
        }
        return true;
    }
    /// Outward normal angle (degrees) of the side nearest to (x, y).
    [[nodiscard]] double nearest_side_normal_deg(double x, double y) const {
        double best = 1e18, angle = 0;
        for (std::size_t i = 0; i < v.size(); ++i) {
            const Vec2 a = v[i], b = v[(i + 1) % v.size()];
            const double nx = b.y - a.y, ny = -(b.x - a.x);
            const double len = std::hypot(nx, ny);
            const double d = std::abs((x - a.x) * nx + (y - a.y) * ny) / len;
            if (d < best) best = d, angle = angle_of({nx, ny});
        }
        return angle;
    }
};

struct SceneSpec {
    int width = 160;
    int height = 120;
    Polygon occluder;
    double shadow_px = 5.0;     // s*: shadow width for every LED
    double object_albedo = 0.8; // gray
    double background_albedo = 0.7;
    double brightness = 0.9;    // of a white, fully lit pixel (fraction of 255)
    double ambient = 0.0;       // gray ambient added everywhere (fraction of 255)
    /// Optional background texture: albedo multiplier per pixel and channel.
    std::vector<double> texture; // 3 * width * height, or empty
};

/// Renders the scene lit by `rig` with each LED i at hue `hue_offset + hue_i`
/// (M1: 0, M2: 180). `only_led` >= 0 lights that LED alone in white
/// (conventional flash images); `white` lights all LEDs white.
inline ColorImage render(const SceneSpec& s, const Rig& rig, double hue_offset, int only_led = -1,
                         bool white = false, bool no_leds = false) {
    ColorImage img(s.width, s.height);
    const int n = rig.size();
    std::vector<double> col(static_cast<std::size_t>(3 * n));
    for (int i = 0; i < n; ++i) {
        double c[3];
        if (white || only_led >= 0) {
            c[0] = c[1] = c[2] = 1.0;
        } else {
            saturated(rig.leds[static_cast<std::size_t>(i)].hue_deg + hue_offset, c);
        }
        for (int k = 0; k < 3; ++k) col[static_cast<std::size_t>(3 * i + k)] = c[k];
    }
    // Normalise so that a fully lit white surface gets `brightness` in its largest channel.
    double full[3] = {0, 0, 0};
    for (int i = 0; i < n; ++i)
        if (only_led < 0 || only_led == i)
            for (int k = 0; k < 3; ++k) full[k] += col[static_cast<std::size_t>(3 * i + k)];
    const double norm = std::max({full[0], full[1], full[2], 1e-9});
    for (int y = 0; y < s.height; ++y) {
        for (int x = 0; x < s.width; ++x) {
            const bool on_object = s.occluder.contains(x, y);
            double rgb[3] = {0, 0, 0};
            if (!no_leds) {
                for (int i = 0; i < n; ++i) {
                    if (only_led >= 0 && i != only_led) continue;
                    const Vec2 u = direction_of(rig.leds[static_cast<std::size_t>(i)].angle_deg);
                    const bool lit = on_object || !s.occluder.contains(x + s.shadow_px * u.x, y + s.shadow_px * u.y);
                    if (!lit) continue;
                    for (int k = 0; k < 3; ++k) rgb[k] += col[static_cast<std::size_t>(3 * i + k)] / norm;
                }
            }
            for (int k = 0; k < 3; ++k) {
                double a = on_object ? s.object_albedo : s.background_albedo;
                if (!on_object && !s.texture.empty())
                    a *= s.texture[static_cast<std::size_t>(3 * (y * s.width + x) + k)];
                const double v = 255.0 * (a * (s.brightness * rgb[k] + s.ambient));
                img.at(x, y)[k] = static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L));
            }
        }
    }
    return img;
}

/// Expected edge pixels: object pixels with a background pixel one step away
/// along the outward normal of the nearest side, whose shadow some LED casts
/// (the LED's direction within 90 degrees of... the normal's opposite). Their
/// label: 1 + nearest LED to that normal.
struct ExpectedEdges {
    std::vector<std::uint8_t> label; // width * height, 0 none
    int count = 0;
};

inline ExpectedEdges expected_edges(const SceneSpec& s, const Rig& rig) {
    ExpectedEdges e;
    e.label.assign(static_cast<std::size_t>(s.width * s.height), 0);
    for (int y = 1; y < s.height - 1; ++y) {
        for (int x = 1; x < s.width - 1; ++x) {
            if (!s.occluder.contains(x, y)) continue;
            bool boundary = false;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx)
                    if ((dx || dy) && !s.occluder.contains(x + dx, y + dy)) boundary = true;
            if (!boundary) continue;
            const double nrm = s.occluder.nearest_side_normal_deg(x, y);
            e.label[static_cast<std::size_t>(y * s.width + x)] =
                static_cast<std::uint8_t>(rig.nearest_led(nrm) + 1);
            ++e.count;
        }
    }
    return e;
}

} // namespace rfcam::test
