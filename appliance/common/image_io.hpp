// SPDX-License-Identifier: MIT
// PNG reading and writing (OpenCV imgcodecs) with one-line errors naming the file.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <string>

namespace rfcam {

/// Reads an 8- or 16-bit color or gray image into RGB (gray is replicated,
/// 16-bit scaled to 8). Returns empty on success, else "PATH: problem".
std::string load_color_image(const std::string& path, ColorImage& out);
/// Reads an 8- or 16-bit image as one 8-bit gray plane (color: its luma).
std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out);
/// Writes an 8-bit single-channel PNG.
std::string save_gray_png(const std::string& path, ConstByteView plane);
/// Writes an 8-bit RGB PNG.
std::string save_color_png(const std::string& path, const ColorImage& image);
/// Writes a 16-bit single-channel PNG.
std::string save_gray16_png(const std::string& path, PlaneView<const std::uint16_t> plane);

} // namespace rfcam
