// SPDX-License-Identifier: MIT
// Pairs of a still scene averaged (PairAverage) and the mean's noise curve
// (NoiseCurve::averaged).
#include "rfcam/pipeline/average.hpp"

#include <cmath>
#include <cstdint>
#include <doctest/doctest.h>
#include <random>

using namespace rfcam;

namespace {

ColorImage flat(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
    ColorImage im(w, h);
    for (std::size_t i = 0; i < im.pixels.size(); i += 3) im.pixels[i] = r, im.pixels[i + 1] = g, im.pixels[i + 2] = b;
    return im;
}

/// Gray `level` plus Gaussian noise of `sigma` codes, rounded (a still scene's frame).
ColorImage noisy(int w, int h, float level, float sigma, std::uint32_t seed) {
    std::mt19937 rng(seed);
    std::normal_distribution<float> n(0.0f, sigma);
    ColorImage im(w, h);
    for (auto& p : im.pixels) p = static_cast<std::uint8_t>(std::clamp(std::lround(level + n(rng)), 0L, 255L));
    return im;
}

NoiseCurve constant_curve(float sigma) {
    NoiseCurve c;
    c.level = {0.0f, 255.0f};
    for (auto& s : c.sigma) s = {sigma, sigma};
    return c;
}

double spread(const ColorImage& a) {
    double s = 0, s2 = 0;
    for (std::uint8_t v : a.pixels) s += v, s2 += double(v) * v;
    const double n = double(a.pixels.size()), m = s / n;
    return std::sqrt(s2 / n - m * m);
}

} // namespace

TEST_CASE("pair average: rounded means, channel order, sizes") {
    PairAverage avg;
    ColorImage m1, m2;
    avg.mean(m1, m2); // nothing added: nothing written
    CHECK(m1.pixels.empty());
    const ColorImage a = flat(4, 2, 10, 20, 30), b = flat(4, 2, 11, 20, 31), c = flat(4, 2, 11, 23, 33);
    REQUIRE(avg.add(a.view(), c.view()).empty());
    REQUIRE(avg.add(b.view(), c.view()).empty());
    CHECK(avg.count() == 2);
    avg.mean(m1, m2);
    REQUIRE(m1.width == 4);
    CHECK(m1.pixels[0] == 11); // (10 + 11 + 1) / 2: halves round up
    CHECK(m1.pixels[1] == 20);
    CHECK(m1.pixels[2] == 31);
    CHECK(m2.pixels[1] == 23);
    REQUIRE(avg.add(c.view(), c.view()).empty());
    avg.mean(m1, m2);
    CHECK(m1.pixels[0] == 11); // (10 + 11 + 11 + 1) / 3
    CHECK(m1.pixels[1] == 21); // (20 + 20 + 23 + 1) / 3
    // BGR frames are read as their colours.
    avg.reset();
    ColorView bgr = a.view();
    bgr.order = ChannelOrder::BGR;
    REQUIRE(avg.add(bgr, bgr).empty());
    avg.mean(m1, m2);
    CHECK(m1.pixels[0] == 30);
    CHECK(m1.pixels[2] == 10);
    // A frame of another size is refused and nothing is added.
    const ColorImage big = flat(8, 2, 1, 1, 1);
    CHECK(avg.add(big.view(), big.view()).find("8x2 pair after 4x2") != std::string::npos);
    CHECK(avg.add(a.view(), big.view()).find("M1 is 4x2, M2 8x2") != std::string::npos);
    CHECK_FALSE(avg.add(ColorView{}, a.view()).empty());
    CHECK(avg.count() == 1);
    // After reset() a new size starts a new mean.
    avg.reset();
    REQUIRE(avg.add(big.view(), big.view()).empty());
    CHECK(avg.width() == 8);
    // The sums hold kMaxPairs frames of 255 and refuse one more.
    avg.reset();
    const ColorImage white = flat(4, 2, 255, 255, 255);
    for (int i = 0; i < PairAverage::kMaxPairs; ++i) REQUIRE(avg.add(white.view(), white.view()).empty());
    CHECK_FALSE(avg.add(white.view(), white.view()).empty());
    avg.mean(m1, m2);
    CHECK(m1.pixels[0] == 255);
}

TEST_CASE("pair average: the mean's noise is the averaged curve's") {
    const float sigma = 3.0f;
    for (int k : {2, 4, 8}) {
        CAPTURE(k);
        PairAverage avg;
        for (int i = 0; i < k; ++i) {
            const ColorImage f = noisy(200, 100, 100.0f, sigma, 7u + 2u * static_cast<std::uint32_t>(i));
            const ColorImage g = noisy(200, 100, 100.0f, sigma, 8u + 2u * static_cast<std::uint32_t>(i));
            REQUIRE(avg.add(f.view(), g.view()).empty());
        }
        ColorImage m1, m2;
        avg.mean(m1, m2);
        const NoiseCurve c = constant_curve(sigma).averaged(k);
        CHECK(c.sigma[1][0] == doctest::Approx(std::sqrt(sigma * sigma / static_cast<float>(k) + 1.0f / 12.0f)));
        CHECK(spread(m1) == doctest::Approx(c.sigma[1][0]).epsilon(0.05));
        CHECK(spread(m2) == doctest::Approx(c.sigma[1][0]).epsilon(0.05));
    }
}

TEST_CASE("averaged noise curve: variances / K plus the rounding, ratios toward 1") {
    NoiseCurve c = constant_curve(2.0f);
    c.level = {10.0f, 100.0f};
    c.sigma = {std::vector<float>{2.0f, 1.0f}, {2.0f, 1.0f}, {4.0f, 2.0f}};
    CHECK(c.averaged(1).sigma == c.sigma);
    CHECK(c.averaged(0).sigma == c.sigma);
    const NoiseCurve a = c.averaged(4);
    CHECK(a.level == c.level);
    CHECK(a.sigma[0][0] == doctest::Approx(std::sqrt(1.0f + 1.0f / 12.0f)));
    CHECK(a.sigma[2][1] == doctest::Approx(std::sqrt(1.0f + 1.0f / 12.0f)));
    CHECK(a.validate().empty());
    CHECK(a.pooling.independent());
    // A demosaic's ratios (correlated noise) keep their correlated part only.
    c.pooling.sharp = {0.4f, 0.5f, 0.4f};
    c.pooling.line = {0.5f, 0.6f, 0.5f};
    c.pooling.diagonal = {0.4f, 0.5f, 0.4f};
    const NoiseCurve d = c.averaged(4);
    const float v0 = (4.0f + 1.0f) / 2.0f / 4.0f; // channel R's mean variance over its levels, / K
    CHECK(d.pooling.sharp[0] == doctest::Approx((0.4f * v0 + 1.0f / 12.0f) / (v0 + 1.0f / 12.0f)));
    CHECK(d.pooling.sharp[0] > 0.4f);
    CHECK(d.pooling.line[1] > 0.6f);
    CHECK(d.pooling.sharp[2] < d.pooling.sharp[0]); // B is noisier: its rounding's share is smaller
    CHECK(d.validate().empty());
}

TEST_CASE("pair average: a still scene has not moved, a moved part has") {
    const NoiseCurve curve = constant_curve(3.0f);
    PairAverage avg;
    double share = 1.0;
    const ColorImage first = noisy(160, 120, 90.0f, 3.0f, 1);
    CHECK_FALSE(avg.moved(first.view(), curve, &share)); // nothing to compare with
    CHECK(share == 0.0);
    REQUIRE(avg.add(first.view(), first.view()).empty());
    for (std::uint32_t i = 2; i < 6; ++i) {
        const ColorImage f = noisy(160, 120, 90.0f, 3.0f, i);
        CHECK_FALSE(avg.moved(f.view(), curve, &share));
        CHECK(share < 0.001);
        REQUIRE(avg.add(f.view(), f.view()).empty());
    }
    // A part 20 x 20 px (2% of the frame) 40 codes brighter.
    ColorImage m = noisy(160, 120, 90.0f, 3.0f, 9);
    for (int y = 50; y < 70; ++y)
        for (int x = 60; x < 80; ++x) m.at(x, y)[1] = static_cast<std::uint8_t>(m.at(x, y)[1] + 40);
    CHECK(avg.moved(m.view(), curve, &share));
    CHECK(share == doctest::Approx(0.021).epsilon(0.2));
    // Noise 4x the curve's (a gain change) everywhere is a change too.
    const ColorImage loud = noisy(160, 120, 90.0f, 12.0f, 10);
    CHECK(avg.moved(loud.view(), curve));
    // Another size, or no curve: not comparable, not moved.
    const ColorImage other = noisy(80, 60, 90.0f, 3.0f, 11);
    CHECK_FALSE(avg.moved(other.view(), curve));
    CHECK_FALSE(avg.moved(m.view(), NoiseCurve{}));
}
