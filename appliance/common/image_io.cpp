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
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    if (in.bad()) return path + ": read error";
    return {};
}

/// Decodes a PNG with libpng's simplified API, which reports problems in
/// `image.message` instead of printing them. Gray stays gray, anything else
/// becomes BGR; alpha is dropped and 16 bits are reduced to 8.
std::string decode_png(const std::string& path, const std::vector<unsigned char>& bytes, cv::Mat& out) {
    png_image image{};
    image.version = PNG_IMAGE_VERSION;
    if (!png_image_begin_read_from_memory(&image, bytes.data(), bytes.size()))
        return path + ": corrupt or truncated PNG (" + image.message + ")";
    const bool gray = (image.format & PNG_FORMAT_FLAG_COLOR) == 0;
    image.format = gray ? PNG_FORMAT_GRAY : PNG_FORMAT_BGR;
    if (image.width < 3 || image.height < 3 || image.width > 16384 || image.height > 16384) {
        png_image_free(&image);
        return path + ": image size " + std::to_string(image.width) + "x" + std::to_string(image.height) +
               " is outside 3x3 .. 16384x16384";
    }
    cv::Mat m(static_cast<int>(image.height), static_cast<int>(image.width), gray ? CV_8UC1 : CV_8UC3);
    const png_color black{0, 0, 0};
    if (!png_image_finish_read(&image, &black, m.data, static_cast<png_int_32>(m.step), nullptr))
        return path + ": corrupt or truncated PNG (" + image.message + ")";
    out = m;
    return {};
}

/// Decodes an image file to an 8-bit Mat with 1 or 3 channels (BGR): PNG
/// through libpng, other formats (JPEG, ...) through OpenCV.
std::string decode(const std::string& path, cv::Mat& out) {
    std::vector<unsigned char> bytes;
    if (auto err = read_file(path, bytes); !err.empty()) return err;
    if (bytes.empty()) return path + ": empty file";
    if (bytes.size() >= 8 && std::memcmp(bytes.data(), kPngSignature, 8) == 0) return decode_png(path, bytes, out);
    cv::Mat m = quiet_imdecode(bytes, cv::IMREAD_UNCHANGED);
    if (m.empty()) return path + ": not a PNG (or other readable image)";
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    if (m.depth() != CV_8U) return path + ": unsupported pixel depth (need 8 or 16 bits)";
    if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
    if (m.channels() == 2) return path + ": gray+alpha images are not supported";
    if (m.cols < 3 || m.rows < 3) return path + ": image too small (" + std::to_string(m.cols) + "x" +
                                          std::to_string(m.rows) + ", need at least 3x3)";
    out = m;
    return {};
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

// Nothing else in rfcam writes to std::cerr (the tools and the daemon log
// with fprintf), so swapping its buffer, under a lock, loses nothing.
cv::Mat quiet_imdecode(std::span<const unsigned char> bytes, int flags) {
    if (bytes.empty()) return {}; // cv::imdecode asserts on an empty buffer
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


std::string load_color_image(const std::string& path, ColorImage& out) {
    cv::Mat m;
    if (auto err = decode(path, m); !err.empty()) return err;
    cv::Mat rgb;
    cv::cvtColor(m, rgb, m.channels() == 1 ? cv::COLOR_GRAY2RGB : cv::COLOR_BGR2RGB);
    ColorImage img(rgb.cols, rgb.rows);
    for (int y = 0; y < rgb.rows; ++y)
        std::memcpy(img.at(0, y), rgb.ptr(y), static_cast<std::size_t>(rgb.cols) * 3);
    out = std::move(img);
    return {};
}

std::string load_gray_image(const std::string& path, Plane<std::uint8_t>& out) {
    cv::Mat m;
    if (auto err = decode(path, m); !err.empty()) return err;
    cv::Mat gray = m;
    if (m.channels() == 3) cv::cvtColor(m, gray, cv::COLOR_BGR2GRAY);
    out.resize(gray.cols, gray.rows);
    for (int y = 0; y < gray.rows; ++y)
        std::memcpy(&out.at(0, y), gray.ptr(y), static_cast<std::size_t>(gray.cols));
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
