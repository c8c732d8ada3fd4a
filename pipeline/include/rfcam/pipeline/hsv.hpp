// SPDX-License-Identifier: MIT
// HSV exactly as OpenCV defines it for float images, and the hue-saturation plane.
#pragma once

#include "rfcam/pipeline/image.hpp"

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

/// HSV planes of an image plus its hue-saturation plane coordinates.
struct HsvPlanes {
    Plane<float> h, s, v, x, y;

    /// Converts an 8-bit color image (bytes scaled by 1/255). Reuses the
    /// planes' buffers when the size is unchanged.
    void compute(ColorView image);
    [[nodiscard]] int width() const { return h.width(); }
    [[nodiscard]] int height() const { return h.height(); }
};

} // namespace rfcam
