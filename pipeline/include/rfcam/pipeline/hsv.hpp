// SPDX-License-Identifier: MIT
// HSV exactly as OpenCV defines it for float images, and the hue-saturation plane.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/params.hpp"

namespace rfcam {

struct Hsv {
    float h = 0.0f; // degrees, [0, 360)
    float s = 0.0f; // [0, 1]
    float v = 0.0f; // [0, 1]
};

/// OpenCV's RGB -> HSV for float input in [0, 1] (cv::cvtColor with
/// COLOR_RGB2HSV on CV_32FC3), reproduced operation for operation:
///   v = max(r, g, b), d = v - min(r, g, b), s = d / (|v| + FLT_EPSILON),
///   h = 60 * (g - b) / (d + FLT_EPSILON)          if v == r
///       60 * (b - r) / (d + FLT_EPSILON) + 120    else if v == g
///       60 * (r - g) / (d + FLT_EPSILON) + 240    otherwise; h += 360 if h < 0.
Hsv rgb_to_hsv(float r, float g, float b);

/// The pixel's position on the hue-saturation plane: s * (cos h, sin h).
struct HsPoint {
    float x = 0.0f;
    float y = 0.0f;
};
HsPoint hs_point(const Hsv& c);

/// The trig-free hexagon point of 8-bit values (HsPlane::Hexagon), computed
/// in exactly this order so every implementation gets the same bits:
///   v = max(r, g, b); i = 1 / v; x = (r - (g + b) * 0.5) * i; y = (0.8660254 * (g - b)) * i
/// and (0, 0) when v == 0.
HsPoint hexagon_point(float r, float g, float b);

/// HSV planes of an image plus its hue-saturation plane coordinates.
/// With HsPlane::Hexagon only x and y are filled, and s holds |(x, y)|.
/// The hexagon hue test, with n2 = x*x + y*y and c = cos(tolerance):
/// dot > c * sqrt(n2), evaluated without the root as
///   c >= 0: dot > 0 && dot*dot > (c*c) * n2;   c < 0: dot > 0 || dot*dot < (c*c) * n2.
bool hexagon_hue_within(float x, float y, float hue_x, float hue_y, float cos_tol);
struct HsvPlanes {
    Plane<float> h, s, v, x, y;

    /// Converts an 8-bit color image (HSV: bytes scaled by 1/255). Reuses
    /// the planes' buffers when the size is unchanged.
    void compute(ColorView image, HsPlane model = HsPlane::Hsv);
    [[nodiscard]] int width() const { return h.width(); }
    [[nodiscard]] int height() const { return h.height(); }
};

} // namespace rfcam
