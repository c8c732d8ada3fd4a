// SPDX-License-Identifier: MIT
// Rig geometry: the ring of N LEDs around the lens, their image directions and hues.
//
// Conventions (docs/architecture.md):
// - Image axes: x right, y down, origin at the top-left pixel.
// - `angle_deg` is the direction from the lens center to the LED in image
//   pixel axes: 0 is +x (right), 90 is +y (down). u_i = (cos, sin).
// - A pixel is in LED i's shadow when an occluder lies between it and the
//   LED, i.e. in direction +u_i from the pixel: shadows fall on the side of an
//   object away from the LED.
// - `hue_deg` is the LED's HSV hue in M1; in M2 it is hue_deg + 180.
#pragma once

#include <string>
#include <vector>

namespace rfcam {

struct Vec2 {
    double x = 0.0;
    double y = 0.0;
};

/// Unit vector of an image-axes angle in degrees.
Vec2 direction_of(double angle_deg);
/// Angle in degrees [0, 360) of a vector.
double angle_of(Vec2 v);
/// Smallest absolute difference of two angles in degrees, in [0, 180].
double angle_distance_deg(double a_deg, double b_deg);
/// Wraps an angle in degrees into [0, 360).
double wrap_deg(double a_deg);
/// cos(tol_deg) as the float every hue test compares dot products with
/// (exactly 0 for 90 degrees).
float hue_cos_tolerance(double tol_deg);

struct Led {
    double angle_deg = 0.0;
    double hue_deg = 0.0;
};

struct Rig {
    std::vector<Led> leds; // in ring order

    /// The paper's default: N LEDs at angle 360/N * i with hue 360/N * i.
    static Rig regular(int n);

    [[nodiscard]] int size() const { return static_cast<int>(leds.size()); }
    /// Empty when the rig is usable; otherwise what is wrong with it.
    [[nodiscard]] std::string validate() const;

    /// The hue (degrees, M1) that a shadow next to a depth edge with outward
    /// normal `normal` takes: the mean on the hue-saturation plane of the LEDs
    /// on the normal's side of the ring (the half the occluder does not hide),
    /// LEDs exactly perpendicular counting half. Add 180 for M2.
    [[nodiscard]] double shadow_hue_deg(Vec2 normal) const;

    /// Index of the LED whose direction is nearest to `angle_deg`.
    [[nodiscard]] int nearest_led(double angle_deg) const;
};

} // namespace rfcam
