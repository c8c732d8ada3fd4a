// SPDX-License-Identifier: MIT
// The image reader every product reader goes through (image_io: rfcam
// extract, the rig's scene images, the replay camera's frames) and the
// in-memory decoders (decode_png_gray/decode_png_rgb: the EDGE_FRAME PNG
// sections; quiet_imdecode: OpenCV's, where the tools link it): any
// bytes either get one printable line of error starting with the file's
// name, or an image within the limits (kMaxImageSide, kMaxImagePixels) of
// exactly the size its header declares, the same size in color and in gray;
// a small accepted image written as PNG reads back to the same pixels.
#include "fuzz_check.hpp"
#include "image_io.hpp"
#include "image_io_cv.hpp"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <cstdint>
#include <cstdio>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace {

bool within_limits(std::int64_t w, std::int64_t h) {
    return w >= 1 && h >= 1 && w <= rfcam::kMaxImageSide && h <= rfcam::kMaxImageSide && w * h <= rfcam::kMaxImagePixels;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::span<const unsigned char> bytes(data, size);
    rfcam::ColorImage color;
    rfcam::Plane<std::uint8_t> gray;
    const std::string err = rfcam::decode_color_image(bytes, "fuzz.png", color);
    const std::string gray_err = rfcam::decode_gray_image(bytes, "fuzz.png", gray);
    FUZZ_CHECK(err == gray_err); // one decoder, two conversions
    std::int64_t hw = 0, hh = 0;
    const bool header = rfcam::image_header_size(bytes, hw, hh);
    if (!err.empty()) {
        FUZZ_CHECK_ERROR_LINE(err, "fuzz.png");
    } else {
        FUZZ_CHECK(header && hw == color.width && hh == color.height);
        FUZZ_CHECK(color.width >= 3 && color.height >= 3 && within_limits(color.width, color.height));
        FUZZ_CHECK(color.pixels.size() == static_cast<std::size_t>(color.width) * color.height * 3);
        FUZZ_CHECK(gray.width() == color.width && gray.height() == color.height);
        if (static_cast<std::int64_t>(color.width) * color.height <= 4096) {
            // Written as an 8-bit RGB PNG (as save_color_png does), read back: the same pixels.
            const cv::Mat rgb(color.height, color.width, CV_8UC3, color.pixels.data());
            cv::Mat bgr(color.height, color.width, CV_8UC3);
            for (int y = 0; y < color.height; ++y)
                for (int x = 0; x < color.width; ++x) {
                    const std::uint8_t* p = color.at(x, y);
                    bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(p[2], p[1], p[0]);
                }
            std::vector<unsigned char> png;
            FUZZ_CHECK(cv::imencode(".png", bgr, png));
            rfcam::ColorImage back;
            FUZZ_CHECK(rfcam::decode_color_image(png, "written.png", back).empty());
            FUZZ_CHECK(back.width == color.width && back.height == color.height && back.pixels == color.pixels);
            // And through the product's own writer (libpng), as rfcamd and save_color_png write.
            std::vector<std::uint8_t> own;
            FUZZ_CHECK(rfcam::encode_png_rgb(color, own, true).empty());
            rfcam::ColorImage again;
            FUZZ_CHECK(rfcam::decode_png_rgb(own, again).empty());
            FUZZ_CHECK(again.width == color.width && again.height == color.height && again.pixels == color.pixels);
        }
    }
    // The EDGE_FRAME sections' decoders: PNG only, no minimum size, within the limits.
    {
        rfcam::Plane<std::uint8_t> g;
        rfcam::ColorImage c;
        const std::string ge = rfcam::decode_png_gray(bytes, g), ce = rfcam::decode_png_rgb(bytes, c);
        FUZZ_CHECK(ge.empty() == ce.empty());
        if (ge.empty()) {
            FUZZ_CHECK(header && size >= 8 && std::memcmp(data, "\x89PNG", 4) == 0);
            FUZZ_CHECK(within_limits(g.width(), g.height()) && g.width() == c.width && g.height() == c.height);
        } else {
            FUZZ_CHECK(one_printable_line(ge) && one_printable_line(ce));
        }
    }
    // OpenCV's in-memory decoder: nothing over the limits, nothing it refuses.
    for (int flags : {cv::IMREAD_GRAYSCALE, cv::IMREAD_COLOR}) {
        const cv::Mat m = rfcam::quiet_imdecode(bytes, flags);
        if (m.empty()) continue;
        FUZZ_CHECK(header && rfcam::image_size_problem(bytes).empty());
        FUZZ_CHECK(within_limits(m.cols, m.rows));
        FUZZ_CHECK(m.channels() == (flags == cv::IMREAD_GRAYSCALE ? 1 : 3));
    }
    return 0;
}
