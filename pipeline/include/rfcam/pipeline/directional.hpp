// SPDX-License-Identifier: MIT
// Epipolar traversal: direction-aligned 3x3 Sobel and non-maximum suppression.
//
// With the LEDs in the lens plane, every epipolar line of a light is parallel
// to its image direction, so traversing "along the epipolar line" is moving in
// a fixed direction over the whole image. A depth edge whose outward normal is
// n (pointing from the occluding object across the discontinuity into its
// shadow) is a negative transition of the shadow confidence when traversing
// along -n: high (shadow) then low (object). Its strength is the derivative
// of the confidence along +n, from the 3x3 Sobel aligned with n
//     m = (n.x * Gx + n.y * Gy) / 4,
// scaled so that a step of height d gives m = d. The edge pixel is the first
// object pixel after the shadow (on the near side of the discontinuity).
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/rig.hpp"

namespace rfcam {

/// 3x3 Sobel derivatives of `in`, each divided by 4, replicating the border.
void sobel(ConstFloatView in, FloatView gx, FloatView gy);

/// The step from a pixel to the next sample along unit direction n: n scaled
/// so that its larger component is 1 (the 3x3 ring, as in Canny).
Vec2 traversal_step(Vec2 n);

/// Directional edge strength along normal n with non-maximum suppression
/// along n. `out` gets m where m > 0 and m is a local maximum along n, 0
/// elsewhere (and on the one-pixel image border). `scratch` holds m for all
/// pixels. Ties between two neighbours (a sharp step) go to the pixel on the
/// object side: keep p when m(p) >= m(p + step) and m(p) > m(p - step).
void directional_nms(ConstFloatView gx, ConstFloatView gy, Vec2 n, FloatView scratch, FloatView out);

/// Edge thinning: Canny's non-maximum suppression along the gradient of the
/// confidence itself, with the gradient direction quantized to the nearest
/// of the 8 neighbours (|gy| <= tan 22.5 |gx|: horizontal, |gx| <= tan 22.5
/// |gy|: vertical, else the diagonal of sign(gx gy)). Each LED direction's
/// NMS keeps one pixel along its own line, but where an edge lies between
/// two ring directions the pixel kept along the ring direction may sit beside
/// the one kept across the edge, doubling it; this keeps only maxima of
/// M = gx^2 + gy^2 across the edge (ties to the object side, as above).
/// out(p) = 1 where p passes, 0 elsewhere and on the border.
void gradient_nms(ConstFloatView gx, ConstFloatView gy, ByteView out);

/// Pixel reached from (x, y) after `i` steps along `step`, rounded to the
/// nearest pixel. Returns false when it leaves the image.
bool step_pixel(int width, int height, int x, int y, Vec2 step, int i, int& qx, int& qy);

} // namespace rfcam
