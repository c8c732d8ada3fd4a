// SPDX-License-Identifier: MIT
// HSV conversion against OpenCV's own cvtColor on random pixels.
#include "rfcam/pipeline/hsv.hpp"

#include <doctest/doctest.h>
#include <opencv2/imgproc.hpp>
#include <random>

using namespace rfcam;

TEST_CASE("rgb_to_hsv equals cv::cvtColor(COLOR_RGB2HSV) on float pixels") {
    std::mt19937 rng(12345);
    std::uniform_int_distribution<int> byte(0, 255);
    const int n = 20000;
    cv::Mat rgb(1, n, CV_32FC3);
    for (int i = 0; i < n; ++i) {
        // Bytes as the pipeline sees them, plus exact ties (gray, two equal channels).
        auto unit = [&] { return static_cast<float>(byte(rng)) / 255.0f; };
        float c[3] = {unit(), unit(), unit()};
        if (i % 10 == 0) c[1] = c[0];
        if (i % 17 == 0) c[2] = c[1] = c[0];
        rgb.at<cv::Vec3f>(0, i) = {c[0], c[1], c[2]};
    }
    cv::Mat hsv;
    cv::cvtColor(rgb, hsv, cv::COLOR_RGB2HSV);
    int worst_h = 0;
    double max_dh = 0, max_ds = 0, max_dv = 0;
    for (int i = 0; i < n; ++i) {
        const cv::Vec3f c = rgb.at<cv::Vec3f>(0, i);
        const cv::Vec3f want = hsv.at<cv::Vec3f>(0, i);
        const Hsv got = rgb_to_hsv(c[0], c[1], c[2]);
        double dh = std::abs(got.h - want[0]);
        dh = std::min(dh, 360.0 - dh);
        if (dh > max_dh) max_dh = dh, worst_h = i;
        max_ds = std::max(max_ds, static_cast<double>(std::abs(got.s - want[1])));
        max_dv = std::max(max_dv, static_cast<double>(std::abs(got.v - want[2])));
    }
    CAPTURE(worst_h);
    CHECK(max_dh < 1e-3);
    CHECK(max_ds < 1e-5);
    CHECK(max_dv == 0.0);
}

TEST_CASE("HsvPlanes on 8-bit BGR equals cvtColor of the image scaled to [0, 1]") {
    std::mt19937 rng(7);
    cv::Mat bgr(37, 53, CV_8UC3);
    cv::randu(bgr, 0, 256);
    HsvPlanes p;
    p.compute({bgr.data, bgr.cols, bgr.rows, static_cast<std::ptrdiff_t>(bgr.step), ChannelOrder::BGR});
    cv::Mat f, hsv;
    bgr.convertTo(f, CV_32F, 1.0 / 255.0);
    cv::cvtColor(f, hsv, cv::COLOR_BGR2HSV);
    double worst = 0;
    for (int y = 0; y < bgr.rows; ++y)
        for (int x = 0; x < bgr.cols; ++x) {
            const cv::Vec3f w = hsv.at<cv::Vec3f>(y, x);
            double dh = std::abs(p.h.at(x, y) - w[0]);
            worst = std::max({worst, std::min(dh, 360.0 - dh), 360.0 * std::abs(p.s.at(x, y) - w[1]),
                              360.0 * std::abs(p.v.at(x, y) - w[2])});
        }
    CHECK(worst < 1e-3);
}
