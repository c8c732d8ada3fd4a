// SPDX-License-Identifier: MIT
// PNG reading and writing (OpenCV imgcodecs) with one-line errors naming the file.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <span>
#include <string>

namespace cv {
class Mat;
}

namespace rfcam {

/// cv::imdecode(bytes, flags) without OpenCV's own lines on stderr: its
/// logger is silenced, and what its decoders print to std::cerr themselves
/// (OpenCV 4.x writes "imdecode_(''): can't read header: ..." there for a
/// corrupt BMP) is dropped, so the caller's one error line is the only one.
/// Exceptions (an empty or corrupt buffer) come back as an empty Mat.
cv::Mat quiet_imdecode(std::span<const unsigned char> bytes, int flags);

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
