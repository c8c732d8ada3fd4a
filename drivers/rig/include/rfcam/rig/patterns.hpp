// SPDX-License-Identifier: MIT
// LED states of the virtual rig as duty cycles: M1, M2, white, single flashes, channels.
//
// A state is N*3 duty cycles in LED order, (R, G, B) per LED, each in [0, 1]:
// exactly what the MCU firmware lights and what VirtualRig::render takes.
#pragma once

#include "rfcam/pipeline/rig.hpp"

#include <array>
#include <vector>

namespace rfcam::sim {

/// RGB in [0, 1] of the fully saturated, full-value HSV hue (degrees); the
/// exact (unrounded) twin of the appliance's hue_to_rgb().
std::array<double, 3> hue_rgb(double hue_deg);

/// Every LED at its hue + hue_offset_deg, fully saturated, all at the same
/// value. When `balance` is set the three channels are scaled so that the
/// ring's sum is neutral (a no-op for N = 2, 3, 4, 6, 8, ... evenly spaced
/// hues, whose saturated colors already sum to gray) and the largest duty is 1.
std::vector<float> duty_hues(const Rig& rig, double hue_offset_deg, bool balance = true);
/// M1: hues H.
std::vector<float> duty_m1(const Rig& rig);
/// M2: hues H + 180 (the complementary ring).
std::vector<float> duty_m2(const Rig& rig);
/// All channels of all LEDs equal, at the mean duty of M1 (so white and M1
/// carry the same light: 0.5 for the 8-LED ring, 1/3 for the RGB rig).
std::vector<float> duty_white(const Rig& rig);
/// LED `led` alone in white (all three sub-LEDs at duty 1): the
/// conventional multi-flash image.
std::vector<float> duty_flash(const Rig& rig, int led);
/// No LED: the ambient image.
std::vector<float> duty_off(const Rig& rig);
/// Sub-LED `channel` (0 R, 1 G, 2 B) at `level`, of LED `led` or of all LEDs
/// when led < 0: the calibration states.
std::vector<float> duty_channel(const Rig& rig, int led, int channel, float level);

} // namespace rfcam::sim
