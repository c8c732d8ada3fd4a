// SPDX-License-Identifier: MIT
// Rig geometry helpers: directions, angle arithmetic, expected shadow hues.
#include "rfcam/pipeline/rig.hpp"

#include <cmath>
#include <numbers>

namespace rfcam {

namespace {
constexpr double kDegToRad = std::numbers::pi / 180.0;
constexpr double kPerpendicularCos = 1e-6;
} // namespace

Vec2 direction_of(double angle_deg) {
    return {std::cos(angle_deg * kDegToRad), std::sin(angle_deg * kDegToRad)};
}

double wrap_deg(double a_deg) {
    double a = std::fmod(a_deg, 360.0);
    if (a < 0.0) a += 360.0;
    if (a >= 360.0) a -= 360.0;
    return a;
}

float hue_cos_tolerance(double tol_deg) {
    // cos 90 is 6e-17 in double: snap it, so a 90 degree tolerance is exactly "dot > 0".
    const double c = std::cos(tol_deg * kDegToRad);
    return static_cast<float>(std::abs(c) < 1e-12 ? 0.0 : c);
}

double angle_of(Vec2 v) { return wrap_deg(std::atan2(v.y, v.x) / kDegToRad); }

double angle_distance_deg(double a_deg, double b_deg) {
    const double d = wrap_deg(a_deg - b_deg);
    return d > 180.0 ? 360.0 - d : d;
}

Rig Rig::regular(int n) {
    Rig rig;
    for (int i = 0; i < n; ++i) {
        const double a = 360.0 * i / n;
        rig.leds.push_back({a, a});
    }
    return rig;
}

std::string Rig::validate() const {
    if (leds.size() < 2) return "a rig needs at least 2 LEDs, got " + std::to_string(leds.size());
    if (leds.size() > 254) return "a rig has at most 254 LEDs, got " + std::to_string(leds.size());
    for (std::size_t i = 0; i < leds.size(); ++i) {
        const Led& l = leds[i];
        if (!std::isfinite(l.angle_deg) || !std::isfinite(l.hue_deg))
            return "LED " + std::to_string(i) + ": angle_deg and hue_deg must be finite";
        for (std::size_t j = 0; j < i; ++j)
            if (angle_distance_deg(leds[j].angle_deg, l.angle_deg) < 1e-3)
                return "LEDs " + std::to_string(j) + " and " + std::to_string(i) +
                       " have the same angle_deg";
    }
    return {};
}

double Rig::shadow_hue_deg(Vec2 normal) const {
    double sx = 0.0, sy = 0.0;
    for (const Led& l : leds) {
        const Vec2 u = direction_of(l.angle_deg);
        const double c = u.x * normal.x + u.y * normal.y;
        const double w = c > kPerpendicularCos ? 1.0 : (c < -kPerpendicularCos ? 0.0 : 0.5);
        const Vec2 h = direction_of(l.hue_deg);
        sx += w * h.x;
        sy += w * h.y;
    }
    return angle_of({sx, sy});
}

int Rig::nearest_led(double angle_deg) const {
    int best = 0;
    double best_d = 1e9;
    for (int i = 0; i < size(); ++i) {
        const double d = angle_distance_deg(leds[static_cast<std::size_t>(i)].angle_deg, angle_deg);
        if (d < best_d - 1e-9) best_d = d, best = i;
    }
    return best;
}

} // namespace rfcam
