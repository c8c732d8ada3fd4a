// SPDX-License-Identifier: MIT
// A published edge frame: label map, optional confidence and M1, metadata, and its encodings (made once, on demand).
#pragma once

#include "protocol.hpp"

#include <vector>

namespace rfcam::daemon {

struct EdgeFrame {
    proto::FrameMeta meta;
    Plane<std::uint8_t> labels;
    Plane<float> confidence; // empty when the pipeline does not compute it
    ColorImage m1;
    // Encodings, filled by the network thread only (the frame is immutable once published).
    std::vector<std::uint8_t> rle, png, m1_png;
    bool have_rle = false, have_png = false, have_m1_png = false;

    void reset_encodings() { have_rle = have_png = have_m1_png = false; }
};

} // namespace rfcam::daemon
