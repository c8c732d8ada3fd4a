// SPDX-License-Identifier: MIT
// The Canny baseline is OpenCV's Canny on the gray M1, labels 255.
#include "rfcam/pipeline/canny.hpp"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>

using namespace rfcam;

TEST_CASE("canny extractor equals cv::Canny on the gray image") {
    cv::Mat rgb(60, 80, CV_8UC3, cv::Scalar(40, 40, 40));
    cv::rectangle(rgb, {20, 15}, {55, 45}, cv::Scalar(200, 180, 160), cv::FILLED);
    cv::circle(rgb, {65, 20}, 8, cv::Scalar(10, 250, 10), cv::FILLED);
    CannyParams p;
    auto ex = make_canny_extractor(p);
    Frames f;
    f.m1 = {rgb.data, rgb.cols, rgb.rows, static_cast<std::ptrdiff_t>(rgb.step), ChannelOrder::RGB};
    EdgeMap out;
    REQUIRE(ex->extract(f, out).empty());
    cv::Mat gray, edges;
    cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
    cv::Canny(gray, edges, p.low, p.high, p.aperture);
    int differ = 0, count = 0;
    for (int y = 0; y < rgb.rows; ++y)
        for (int x = 0; x < rgb.cols; ++x) {
            differ += (out.labels.at(x, y) != 0) != (edges.at<std::uint8_t>(y, x) != 0);
            count += out.labels.at(x, y) == 255;
            CHECK((out.labels.at(x, y) == 0 || out.labels.at(x, y) == 255));
        }
    CHECK(differ == 0);
    CHECK(count > 100);
}
