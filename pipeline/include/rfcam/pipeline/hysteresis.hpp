// SPDX-License-Identifier: MIT
// Connected components and hysteresis thresholding of edge candidates (Canny-like).
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <cstdint>
#include <vector>

namespace rfcam {

/// Buffers of the flood fill, kept between frames so steady state allocates nothing.
struct HysteresisScratch {
    std::vector<int> stack;
    std::vector<std::uint8_t> reached;
};

/// Keeps the 8-connected components of candidate pixels (label != 0) that
/// contain at least one pixel with strength >= high; candidates below `low`
/// are dropped first. Dropped pixels get label 0 and strength 0.
void hysteresis(ByteView labels, FloatView strength, float low, float high, HysteresisScratch& scratch);

} // namespace rfcam
