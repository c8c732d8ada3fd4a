// SPDX-License-Identifier: MIT
// Shadow confidence maps: single-shot (saturation of M1) and two-shot (Equation 1).
#pragma once

#include "rfcam/pipeline/hsv.hpp"

namespace rfcam {

/// Algorithm 1, step 3: the saturation of M1. Shadows, lit by half the hue
/// circle, are saturated; non-shadow regions, lit by all of it, are neutral.
void single_shot_confidence(const HsvPlanes& m1, FloatView out);

/// Algorithm 2, step 3 (Equation 1): D_HS(M1, M2), the distance between the
/// two pixels on the hue-saturation plane, in [0, 2]. Shadow colors are
/// complementary in M1 and M2 (far apart); texture and ambient light give the
/// same color in both (distance near 0).
void two_shot_confidence(const HsvPlanes& m1, const HsvPlanes& m2, FloatView out);

} // namespace rfcam
