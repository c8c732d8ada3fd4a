// SPDX-License-Identifier: MIT
// Image reading and writing with one-line errors naming the file: PNG through
// libpng; JPEG and BMP through OpenCV where a program links image_io_cv.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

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
/// The same for a size already known ("image size WxH is over the limit (...)").
std::string image_dimensions_problem(std::int64_t width, std::int64_t height);

/// An 8-bit image as decoded: rows packed, gray (1 channel) or RGB (3).
struct DecodedImage {
    int width = 0, height = 0, channels = 0;
    std::vector<std::uint8_t> pixels;
};

/// JPEG and BMP (any non-PNG image whose header image_size_problem()
/// accepted) are decoded by this function when one is registered: gray or
/// RGB, or "NAME: problem". `rfcam_drivers_io_cv`
/// (image_io_cv.cpp, OpenCV imgcodecs) registers one when it is linked, as
/// the rfcam tool and the tests do; rfcamd does not link it (OpenCV's codecs
/// bring some 100 libraries, about 30 MiB of resident pages, for formats the
/// camera never produces), so there a JPEG or BMP is refused with one line.
using OtherImageDecoder = std::string (*)(std::span<const unsigned char> bytes, const std::string& name, DecodedImage& out);
void set_other_image_decoder(OtherImageDecoder decoder);
[[nodiscard]] OtherImageDecoder other_image_decoder();

/// Reads an 8- or 16-bit color or gray image into RGB (gray is replicated,
/// 16-bit scaled to 8). Returns empty on success, else "PATH: problem" (one
/// line). PNG, JPEG and BMP, within the limits above.
std::string load_color_image(const std::string& path, ColorImage& out);
/// Reads an 8- or 16-bit image as one 8-bit gray plane (color: its luma).
std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out);
/// The same two on the bytes of a file already in memory; `name` starts the error.
std::string decode_color_image(std::span<const unsigned char> bytes, const std::string& name, ColorImage& out);
std::string decode_gray_image(std::span<const unsigned char> bytes, const std::string& name, Plane<std::uint8_t>& out);
/// A PNG in memory as one 8-bit gray plane (color: libpng's luma) or as RGB,
/// any size within the limits above (no 3x3 minimum); empty on success, else
/// the problem without a name ("not a PNG", "corrupt or truncated PNG (...)").
std::string decode_png_gray(std::span<const unsigned char> bytes, Plane<std::uint8_t>& out);
std::string decode_png_rgb(std::span<const unsigned char> bytes, ColorImage& out);
/// PNG bytes of an 8-bit gray plane or an RGB image (libpng); `fast`: zlib
/// level 1. Empty on success, else "PNG encoding failed (...)".
std::string encode_png_gray(ConstByteView plane, std::vector<std::uint8_t>& out, bool fast = false);
std::string encode_png_rgb(const ColorImage& image, std::vector<std::uint8_t>& out, bool fast = false);
/// Writes an 8-bit single-channel PNG.
std::string save_gray_png(const std::string& path, ConstByteView plane);
/// Writes an 8-bit RGB PNG.
std::string save_color_png(const std::string& path, const ColorImage& image);
/// Writes a 16-bit single-channel PNG.
std::string save_gray16_png(const std::string& path, PlaneView<const std::uint16_t> plane);

} // namespace rfcam
