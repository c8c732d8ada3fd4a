// SPDX-License-Identifier: MIT
// Pictures of edge maps in the style of the paper's figures.
#pragma once

#include "rfcam/pipeline/extractor.hpp"

namespace rfcam {

/// RGB of a fully saturated, full-value hue (degrees).
void hue_to_rgb(double hue_deg, std::uint8_t rgb[3]);

/// The background image dimmed to `dim`, with each edge pixel painted in its
/// LED's M1 hue (label k: LED k-1); label 255 (Canny) is painted white.
/// `dilate` widens edges by one pixel for visibility (the label map is not).
ColorImage render_edges(ColorView background, ConstByteView labels, const Rig& rig, float dim = 0.35f,
                        bool dilate = true);

/// A confidence map as 8-bit gray, `full_scale` mapping to 255.
Plane<std::uint8_t> confidence_to_gray(ConstFloatView confidence, float full_scale);

} // namespace rfcam
