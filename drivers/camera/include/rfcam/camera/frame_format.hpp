// SPDX-License-Identifier: MIT
// Turning a mapped camera buffer (libcamera pixel format, stride) into the pipeline's RGB view.
//
// libcamera names formats after DRM fourccs, which list components from the
// most significant bit of a little-endian word: RGB888 is stored B, G, R in
// memory (a BGR view, no copy) and XRGB8888 is B, G, R, X (repacked to three
// bytes, one copy).
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

namespace rfcam::camera {

enum class PixelLayout { RGB888, XRGB8888 };

/// "RGB888" or "XRGB8888" (libcamera's names). False for anything else.
bool parse_pixel_layout(std::string_view name, PixelLayout& out);
std::string_view pixel_layout_name(PixelLayout layout);
int bytes_per_pixel(PixelLayout layout);

/// Describes one mapped plane of a completed buffer.
struct MappedPlane {
    const std::uint8_t* data = nullptr;
    std::size_t length = 0; // bytes mapped
    int width = 0;
    int height = 0;
    std::size_t stride = 0; // bytes per row
    PixelLayout layout = PixelLayout::RGB888;
};

/// A view of the plane's pixels for the pipeline. RGB888 is viewed in place
/// (order BGR); XRGB8888 is repacked into `scratch` (sized once, reused).
/// Returns an empty string on success, otherwise what is wrong with the
/// plane (short buffer, stride smaller than a row, bad size).
std::string view_frame(const MappedPlane& plane, ColorImage& scratch, ColorView& out);

} // namespace rfcam::camera
