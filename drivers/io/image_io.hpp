// SPDX-License-Identifier: MIT
// PNG reading and writing (OpenCV imgcodecs) with one-line errors naming the file.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

namespace cv {
class Mat;
}

namespace rfcam {

/// What an image may cost (docs/testing.md, "Input limits"): every reader of
/// rfcam (rfcam extract, the rig's scene images, the replay camera's frames,
/// the PNG sections of an EDGE_FRAME) refuses, before decoding a pixel, a file
/// over kMaxImageFileBytes and an image whose header declares a side over
/// kMaxImageSide or more than kMaxImagePixels pixels (the camera's largest
/// frame, 4096 x 4096). Peak memory of one accepted image: the file plus about
/// 9 bytes a pixel (decoded, converted, returned), at most about 215 MiB (a
/// progressive JPEG 6 bytes a pixel more: libjpeg's coefficients).
inline constexpr int kMaxImageSide = 8192;
inline constexpr std::int64_t kMaxImagePixels = std::int64_t{4096} * 4096;
inline constexpr std::size_t kMaxImageFileBytes = std::size_t{64} << 20;

/// The width and height the header of a PNG, JPEG or BMP declares, read
/// without decoding anything (PNG: IHDR; JPEG: the first SOFn; BMP: the info
/// header, as OpenCV reads it). False for any other bytes or an unreadable header.
bool image_header_size(std::span<const unsigned char> bytes, std::int64_t& width, std::int64_t& height);
/// Empty when the header declares a size within the limits above, else the
/// problem ("image size 16384x16384 is over the limit (...)", "not a PNG (or
/// other readable image)"), without a file name.
std::string image_size_problem(std::span<const unsigned char> bytes);

/// cv::imdecode(bytes, flags) without OpenCV's own lines on stderr: its
/// logger is silenced, and what its decoders print to std::cerr themselves
/// (OpenCV 4.x writes "imdecode_(''): can't read header: ..." there for a
/// corrupt BMP) is dropped, so the caller's one error line is the only one.
/// Exceptions (an empty or corrupt buffer) come back as an empty Mat, and so
/// does anything image_size_problem() refuses (only PNG, JPEG and BMP within
/// the limits reach OpenCV's decoders).
cv::Mat quiet_imdecode(std::span<const unsigned char> bytes, int flags);

/// Reads an 8- or 16-bit color or gray image into RGB (gray is replicated,
/// 16-bit scaled to 8). Returns empty on success, else "PATH: problem" (one
/// line). PNG, JPEG and BMP, within the limits above.
std::string load_color_image(const std::string& path, ColorImage& out);
/// Reads an 8- or 16-bit image as one 8-bit gray plane (color: its luma).
std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out);
/// The same two on the bytes of a file already in memory; `name` starts the error.
std::string decode_color_image(std::span<const unsigned char> bytes, const std::string& name, ColorImage& out);
std::string decode_gray_image(std::span<const unsigned char> bytes, const std::string& name, Plane<std::uint8_t>& out);
/// Writes an 8-bit single-channel PNG.
std::string save_gray_png(const std::string& path, ConstByteView plane);
/// Writes an 8-bit RGB PNG.
std::string save_color_png(const std::string& path, const ColorImage& image);
/// Writes a 16-bit single-channel PNG.
std::string save_gray16_png(const std::string& path, PlaneView<const std::uint16_t> plane);

} // namespace rfcam
