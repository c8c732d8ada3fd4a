// SPDX-License-Identifier: MIT
// PNG I/O through OpenCV: files are read whole first so errors can say what failed.
#include "image_io.hpp"

#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <png.h>
#include <sstream>
#include <vector>

namespace rfcam {

namespace {

constexpr unsigned char kPngSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};

std::string read_file(const std::string& path, std::vector<unsigned char>& bytes) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return path + ": cannot open (" + std::strerror(errno) + ")";
    // At most kMaxImageFileBytes + 1 bytes are read, whatever the file (a
    // pipe or a device too), so that more is refused without reading it all.
    bytes.clear();
    std::vector<char> chunk(std::size_t{1} << 16);
    while (in && bytes.size() <= kMaxImageFileBytes) {
        in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
        const auto n = static_cast<std::size_t>(in.gcount());
        bytes.insert(bytes.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n));
    }
    if (in.bad()) return path + ": read error";
    if (bytes.size() > kMaxImageFileBytes)
        return path + ": more than " + std::to_string(kMaxImageFileBytes) + " bytes, the most an image file may have";
    return {};
}

std::uint32_t be32(const unsigned char* p) {
    return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}
std::uint32_t le32(const unsigned char* p) {
    return std::uint32_t{p[0]} | (std::uint32_t{p[1]} << 8) | (std::uint32_t{p[2]} << 16) | (std::uint32_t{p[3]} << 24);
}
std::uint16_t le16(const unsigned char* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }

/// The first SOFn of a JPEG, found as libjpeg finds it: segments in order,
/// bytes between segments skipped up to the next 0xFF (libjpeg warns and
/// goes on), fill bytes 0xFF skipped, SOS or EOI before a SOFn unreadable.
bool jpeg_size(std::span<const unsigned char> b, std::int64_t& width, std::int64_t& height) {
    std::size_t i = 2; // after SOI
    while (i < b.size()) {
        while (i < b.size() && b[i] != 0xFF) ++i; // extraneous bytes
        while (i < b.size() && b[i] == 0xFF) ++i; // fill bytes
        if (i >= b.size()) return false;
        const unsigned char marker = b[i++];
        if (marker == 0x00 || marker == 0x01 || (marker >= 0xD0 && marker <= 0xD7)) continue; // no length
        if (marker == 0xD8 || marker == 0xD9 || marker == 0xDA) return false;                  // SOI, EOI, SOS
        if (b.size() - i < 2) return false;
        const std::size_t len = static_cast<std::size_t>(b[i] << 8 | b[i + 1]);
        if (len < 2 || b.size() - i < len) return false;
        const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 && marker != 0xCC;
        if (sof) {
            if (len < 8) return false;
            height = b[i + 3] << 8 | b[i + 4];
            width = b[i + 5] << 8 | b[i + 6];
            return true;
        }
        i += len;
    }
    return false;
}

std::string size_problem(std::int64_t width, std::int64_t height) {
    if (width > kMaxImageSide || height > kMaxImageSide || width * height > kMaxImagePixels)
        return "image size " + std::to_string(width) + "x" + std::to_string(height) + " is over the limit (" +
               std::to_string(kMaxImageSide) + " on a side, " + std::to_string(kMaxImagePixels) + " pixels)";
    return {};
}

/// Decodes a PNG with libpng's simplified API, which reports problems in
/// `image.message` instead of printing them. Gray stays gray, anything else
/// becomes BGR; alpha is dropped and 16 bits are reduced to 8.
std::string decode_png(const std::string& path, std::span<const unsigned char> bytes, cv::Mat& out) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size()))
        return path + ": corrupt or truncated PNG (" + image.message + ")";
    const bool gray = (image.format & PNG_FORMAT_FLAG_COLOR) == 0;
    image.format = gray ? PNG_FORMAT_GRAY : PNG_FORMAT_BGR;
    // The header alone is read so far: the size is checked before the pixels are allocated.
    if (auto p = size_problem(image.width, image.height); !p.empty()) {
        png_image_free(&image);
        return path + ": " + p;
    }
    if (image.width < 3 || image.height < 3) {
        png_image_free(&image);
        return path + ": image too small (" + std::to_string(image.width) + "x" + std::to_string(image.height) +
               ", need at least 3x3)";
    }
    cv::Mat m(static_cast<int>(image.height), static_cast<int>(image.width), gray ? CV_8UC1 : CV_8UC3);
    const png_color black{0, 0, 0};
    if (!png_image_finish_read(&image, &black, m.data, static_cast<png_int_32>(m.step), nullptr))
        return path + ": corrupt or truncated PNG (" + image.message + ")";
    out = m;
    return {};
}

/// Decodes an image file to an 8-bit Mat with 1 or 3 channels (BGR): PNG
/// through libpng, JPEG and BMP through OpenCV, each size checked on the header first.
std::string decode(std::span<const unsigned char> bytes, const std::string& path, cv::Mat& out) {
    if (bytes.empty()) return path + ": empty file";
    if (bytes.size() > kMaxImageFileBytes)
        return path + ": more than " + std::to_string(kMaxImageFileBytes) + " bytes, the most an image file may have";
    if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngSignature, 8) == 0) return decode_png(path, bytes, out);
    if (auto p = image_size_problem(bytes); !p.empty()) return path + ": " + p;
    cv::Mat m = quiet_imdecode(bytes, cv::IMREAD_UNCHANGED);
    if (m.empty()) return path + ": not a PNG (or other readable image)";
    if (auto p = size_problem(m.cols, m.rows); !p.empty()) return path + ": " + p; // the header said otherwise
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    if (m.depth() != CV_8U) return path + ": unsupported pixel depth (need 8 or 16 bits)";
    if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
    if (m.channels() == 2) return path + ": gray+alpha images are not supported";
    if (m.cols < 3 || m.rows < 3) return path + ": image too small (" + std::to_string(m.cols) + "x" +
                                          std::to_string(m.rows) + ", need at least 3x3)";
    out = m;
    return {};
}

std::string decode_file(const std::string& path, cv::Mat& out) {
    std::vector<unsigned char> bytes;
    if (auto err = read_file(path, bytes); !err.empty()) return err;
    return decode(bytes, path, out);
}

std::string encode(const std::string& path, const cv::Mat& m) {
    std::vector<unsigned char> bytes;
    try {
        if (!cv::imencode(".png", m, bytes)) return path + ": PNG encoding failed";
    } catch (const cv::Exception& e) {
        return path + ": PNG encoding failed: " + e.what();
    }
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    if (!out) return path + ": cannot create (" + std::strerror(errno) + ")";
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.close();
    if (!out) return path + ": write error";
    return {};
}

} // namespace

bool image_header_size(std::span<const unsigned char> b, std::int64_t& width, std::int64_t& height) {
    if (b.size() >= 24 && std::memcmp(b.data(), kPngSignature, 8) == 0) {
        // IHDR comes first (libpng refuses anything else): length 13, then width and height.
        if (be32(b.data() + 8) != 13 || std::memcmp(b.data() + 12, "IHDR", 4) != 0) return false;
        width = be32(b.data() + 16);
        height = be32(b.data() + 20);
        return true;
    }
    if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return jpeg_size(b, width, height);
    if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
        // OpenCV's BMP reader: an info header of 12 bytes (16-bit sizes) or at
        // least 36 (signed 32-bit, a negative height is a top-down image).
        const std::uint32_t info = le32(b.data() + 14);
        if (info == 12) {
            width = le16(b.data() + 18);
            height = le16(b.data() + 20);
            return true;
        }
        if (info < 36 || info > 1024) return false;
        width = static_cast<std::int32_t>(le32(b.data() + 18));
        height = static_cast<std::int32_t>(le32(b.data() + 22));
        if (height < 0) height = -height; // int32 min: 2^31, over the limit
        return width >= 0;
    }
    return false;
}

std::string image_size_problem(std::span<const unsigned char> bytes) {
    std::int64_t w = 0, h = 0;
    if (!image_header_size(bytes, w, h)) return "not a PNG (or other readable image)";
    return size_problem(w, h);
}

// Nothing else in rfcam writes to std::cerr (the tools and the daemon log
// with fprintf), so swapping its buffer, under a lock, loses nothing.
cv::Mat quiet_imdecode(std::span<const unsigned char> bytes, int flags) {
    if (bytes.empty()) return {}; // cv::imdecode asserts on an empty buffer
    if (bytes.size() > kMaxImageFileBytes || !image_size_problem(bytes).empty()) return {};
    static std::mutex mutex;
    std::lock_guard lock(mutex);
    cv::utils::logging::setLogLevel(cv::utils::logging::LOG_LEVEL_SILENT);
    std::ostringstream sink;
    std::streambuf* const saved = std::cerr.rdbuf(sink.rdbuf());
    cv::Mat m;
    try {
        const cv::Mat buf(1, static_cast<int>(bytes.size()), CV_8UC1, const_cast<unsigned char*>(bytes.data()));
        m = cv::imdecode(buf, flags);
    } catch (...) {
        m.release();
    }
    std::cerr.rdbuf(saved);
    return m;
}


namespace {

void to_color(const cv::Mat& m, ColorImage& out) {
    cv::Mat rgb;
    cv::cvtColor(m, rgb, m.channels() == 1 ? cv::COLOR_GRAY2RGB : cv::COLOR_BGR2RGB);
    ColorImage img(rgb.cols, rgb.rows);
    for (int y = 0; y < rgb.rows; ++y)
        std::memcpy(img.at(0, y), rgb.ptr(y), static_cast<std::size_t>(rgb.cols) * 3);
    out = std::move(img);
}

void to_gray(const cv::Mat& m, Plane<std::uint8_t>& out) {
    cv::Mat gray = m;
    if (m.channels() == 3) cv::cvtColor(m, gray, cv::COLOR_BGR2GRAY);
    out.resize(gray.cols, gray.rows);
    for (int y = 0; y < gray.rows; ++y)
        std::memcpy(&out.at(0, y), gray.ptr(y), static_cast<std::size_t>(gray.cols));
}

} // namespace

std::string load_color_image(const std::string& path, ColorImage& out) {
    cv::Mat m;
    if (auto err = decode_file(path, m); !err.empty()) return err;
    to_color(m, out);
    return {};
}

std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out) {
    cv::Mat m;
    if (auto err = decode_file(path, m); !err.empty()) return err;
    to_gray(m, out);
    return {};
}

std::string decode_color_image(std::span<const unsigned char> bytes, const std::string& name, ColorImage& out) {
    cv::Mat m;
    if (auto err = decode(bytes, name, m); !err.empty()) return err;
    to_color(m, out);
    return {};
}

std::string decode_gray_image(std::span<const unsigned char> bytes, const std::string& name, Plane<std::uint8_t>& out) {
    cv::Mat m;
    if (auto err = decode(bytes, name, m); !err.empty()) return err;
    to_gray(m, out);
    return {};
}

std::string save_gray_png(const std::string& path, ConstByteView plane) {
    const cv::Mat m(plane.height, plane.width, CV_8UC1, const_cast<std::uint8_t*>(plane.data),
                    static_cast<std::size_t>(plane.stride));
    return encode(path, m);
}

std::string save_gray16_png(const std::string& path, PlaneView<const std::uint16_t> plane) {
    const cv::Mat m(plane.height, plane.width, CV_16UC1, const_cast<std::uint16_t*>(plane.data),
                    static_cast<std::size_t>(plane.stride) * 2);
    return encode(path, m);
}

std::string save_color_png(const std::string& path, const ColorImage& image) {
    const cv::Mat rgb(image.height, image.width, CV_8UC3, const_cast<std::uint8_t*>(image.pixels.data()),
                      static_cast<std::size_t>(image.width) * 3);
    cv::Mat bgr;
    cv::cvtColor(rgb, bgr, cv::COLOR_RGB2BGR);
    return encode(path, bgr);
}

} // namespace rfcam
