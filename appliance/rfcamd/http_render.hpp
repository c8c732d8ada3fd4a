// SPDX-License-Identifier: MIT
// Pictures the HTTP server serves: an edge frame's layers composed into one RGB image, PNG and JPEG.
#pragma once

#include "edge_frame.hpp"
#include "rfcam/pipeline/extractor.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::daemon {

/// Layers of a picture (`/snapshot.png?layers=edges,m1,confidence`).
enum LayerBit : unsigned {
    LAYER_EDGES = 1u,      // edge pixels in their LED's M1 hue, on top
    LAYER_M1 = 2u,         // the M1 frame (dimmed to 35% when edges are drawn over it)
    LAYER_CONFIDENCE = 4u, // the shadow confidence as gray (full scale 1), over M1 by per-pixel maximum
};
inline constexpr unsigned kDefaultLayers = LAYER_EDGES | LAYER_M1;

/// Parses a comma-separated layer list ("edges,m1"). Empty on success, else
/// the problem ("unknown layer 'x' (edges, m1, confidence)").
std::string parse_layers(std::string_view list, unsigned& layers);

/// Composes the layers of `f` (labels are always there; M1 and confidence
/// when the frame carries them). Edges are widened by one pixel when
/// `dilate` (the live view), as `rfcam get --vis` draws them.
ColorImage render_layers(const EdgeFrame& f, const Rig& rig, unsigned layers, bool dilate);

/// Baseline JPEG with full-resolution chroma (4:4:4: one-pixel colored edges
/// keep their hue). Empty on success, else the problem.
std::string jpeg_encode(const ColorImage& image, int quality, std::vector<std::uint8_t>& out);

} // namespace rfcam::daemon
