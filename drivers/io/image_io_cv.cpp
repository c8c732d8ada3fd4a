// SPDX-License-Identifier: MIT
// JPEG and BMP through OpenCV imgcodecs, registered with image_io when linked
// (an OBJECT library, so the registration below is always part of the program).
#include "image_io_cv.hpp"

#include "image_io.hpp"

#include <cstring>
#include <iostream>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/core/utils/logger.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace rfcam {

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

/// A JPEG or BMP (header already checked against the limits) to 8 bits, 1 or 3 channels.
std::string decode_other(std::span<const unsigned char> bytes, const std::string& path, DecodedImage& out) {
    cv::Mat m = quiet_imdecode(bytes, cv::IMREAD_UNCHANGED);
    if (m.empty()) return path + ": not a PNG (or other readable image)";
    if (auto p = image_dimensions_problem(m.cols, m.rows); !p.empty()) return path + ": " + p; // the header said otherwise
    if (m.depth() == CV_16U) m.convertTo(m, CV_8U, 1.0 / 257.0);
    if (m.depth() != CV_8U) return path + ": unsupported pixel depth (need 8 or 16 bits)";
    if (m.channels() == 4) cv::cvtColor(m, m, cv::COLOR_BGRA2BGR);
    if (m.channels() == 2) return path + ": gray+alpha images are not supported";
    if (m.channels() == 3) cv::cvtColor(m, m, cv::COLOR_BGR2RGB);
    out.width = m.cols, out.height = m.rows, out.channels = m.channels();
    out.pixels.resize(static_cast<std::size_t>(m.cols) * m.rows * m.channels());
    const std::size_t row = static_cast<std::size_t>(m.cols) * m.channels();
    for (int y = 0; y < m.rows; ++y) std::memcpy(out.pixels.data() + y * row, m.ptr(y), row);
    return {};
}

const bool registered = (set_other_image_decoder(&decode_other), true);

} // namespace

} // namespace rfcam
