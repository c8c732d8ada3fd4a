// SPDX-License-Identifier: MIT
// Turning a mapped camera buffer into the pipeline's RGB view.
#include "rfcam/camera/frame_format.hpp"

namespace rfcam::camera {

bool parse_pixel_layout(std::string_view name, PixelLayout& out) {
    if (name == "RGB888") {
        out = PixelLayout::RGB888;
        return true;
    }
    if (name == "XRGB8888") {
        out = PixelLayout::XRGB8888;
        return true;
    }
    return false;
}

std::string_view pixel_layout_name(PixelLayout layout) {
    return layout == PixelLayout::RGB888 ? "RGB888" : "XRGB8888";
}

int bytes_per_pixel(PixelLayout layout) { return layout == PixelLayout::RGB888 ? 3 : 4; }

std::string view_frame(const MappedPlane& plane, ColorImage& scratch, ColorView& out) {
    if (plane.data == nullptr) return "no mapped memory";
    if (plane.width <= 0 || plane.height <= 0 || plane.width > 16384 || plane.height > 16384)
        return "bad frame size " + std::to_string(plane.width) + "x" + std::to_string(plane.height);
    const std::size_t row_bytes = static_cast<std::size_t>(plane.width) * bytes_per_pixel(plane.layout);
    if (plane.stride < row_bytes)
        return "stride " + std::to_string(plane.stride) + " is less than a row (" + std::to_string(row_bytes) +
               " bytes)";
    const std::size_t need = plane.stride * static_cast<std::size_t>(plane.height - 1) + row_bytes;
    if (plane.length < need)
        return "buffer holds " + std::to_string(plane.length) + " bytes, a " + std::to_string(plane.width) + "x" +
               std::to_string(plane.height) + " frame needs " + std::to_string(need);
    if (plane.layout == PixelLayout::RGB888) {
        out = ColorView{plane.data, plane.width, plane.height, static_cast<std::ptrdiff_t>(plane.stride),
                        ChannelOrder::BGR};
        return {};
    }
    if (scratch.width != plane.width || scratch.height != plane.height) scratch = ColorImage(plane.width, plane.height);
    for (int y = 0; y < plane.height; ++y) {
        const std::uint8_t* src = plane.data + plane.stride * static_cast<std::size_t>(y);
        std::uint8_t* dst = scratch.at(0, y);
        for (int x = 0; x < plane.width; ++x) {
            // Memory order B, G, R, X: write R, G, B.
            dst[3 * x + 0] = src[4 * x + 2];
            dst[3 * x + 1] = src[4 * x + 1];
            dst[3 * x + 2] = src[4 * x + 0];
        }
    }
    out = scratch.view();
    return {};
}

} // namespace rfcam::camera
