// SPDX-License-Identifier: MIT
// estimate_noise_curve(): the temporal noise of a flash pair from the pair itself.
#include "rfcam/pipeline/noise.hpp"

#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>

using namespace rfcam;

namespace {

/// The sensor's noise in this file: shot plus read noise in linear codes.
double true_sigma(double level) { return std::sqrt(0.6 + 0.025 * level); }

/// A pair of one textured surface under two lights: per-pixel random albedo
/// (0.15..0.95, a texture far stronger than the noise), per-channel surface
/// colour, light ramps across the frame, the second light's ratio to the
/// first varying smoothly (up to +-8 %); Gaussian noise of true_sigma(),
/// rounded and clipped to 8 bits.
void make_pair(ColorImage& m1, ColorImage& m2, int w, int h, std::uint32_t seed) {
    m1 = ColorImage(w, h);
    m2 = ColorImage(w, h);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> albedo(0.15, 0.95);
    std::normal_distribution<double> unit(0.0, 1.0);
    const double colour[3] = {1.0, 0.9, 0.8};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const double a = albedo(rng);
            const double l1 = 60.0 + 220.0 * x / w;
            const double l2 = l1 * (1.0 + 0.08 * std::sin(y / 23.0) * std::cos(x / 31.0));
            for (int c = 0; c < 3; ++c) {
                const double v1 = a * colour[c] * l1, v2 = a * colour[c] * l2;
                auto code = [&](double v) {
                    return static_cast<std::uint8_t>(std::clamp(std::lround(v + true_sigma(v) * unit(rng)), 0L, 255L));
                };
                m1.at(x, y)[c] = code(v1);
                m2.at(x, y)[c] = code(v2);
            }
        }
}

} // namespace

TEST_CASE("estimate_noise_curve: a textured pair's temporal noise within 8 % at every level it samples") {
    ColorImage m1, m2;
    make_pair(m1, m2, 320, 240, 7);
    std::string why;
    const NoiseCurve est = estimate_noise_curve(m1.view(), m2.view(), why);
    REQUIRE_MESSAGE(!est.empty(), why);
    CHECK(why.empty());
    CHECK(est.validate() == "");
    // The texture defeats a single-frame estimate: the Laplacian residual of M1 alone is several sigmas.
    double lap2 = 0.0;
    int n = 0;
    for (int y = 1; y + 1 < 240; y += 3)
        for (int x = 1; x + 1 < 320; x += 3) {
            int l = 0;
            static constexpr int k[9] = {1, -2, 1, -2, 4, -2, 1, -2, 1};
            for (int dy = -1, i = 0; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx, ++i) l += k[i] * m1.at(x + dx, y + dy)[1];
            lap2 += (l / 6.0) * (l / 6.0);
            ++n;
        }
    CHECK(std::sqrt(lap2 / n) > 5.0 * true_sigma(128.0));
    // Levels 30..180 hold enough pixels in every channel; the held ends lie outside.
    int checked = 0;
    for (std::size_t i = 0; i < est.level.size(); ++i) {
        const double lv = est.level[i];
        if (lv < 30.0 || lv > 180.0) continue;
        for (int c = 0; c < 3; ++c) {
            CAPTURE(lv);
            CAPTURE(c);
            CHECK(est.sigma[static_cast<std::size_t>(c)][i] / true_sigma(lv) == doctest::Approx(1.0).epsilon(0.08));
        }
        ++checked;
    }
    CHECK(checked >= 15);
    // The curve covers 0..255 for the fit: the ends held every 16 codes.
    CHECK(est.level.front() < 16.0f);
    CHECK(est.level.back() > 239.0f);
    // And the quadratic fitted to it stays within 10 % over the sampled range.
    const NoiseModel m = NoiseModel::fit(est);
    for (double lv = 30.0; lv <= 180.0; lv += 10.0)
        for (int c = 0; c < 3; ++c) {
            CAPTURE(lv);
            CHECK(std::sqrt(m.variance(c, static_cast<float>(lv))) / true_sigma(lv) == doctest::Approx(1.0).epsilon(0.10));
        }
}

TEST_CASE("estimate_noise_curve: channel order is honoured") {
    ColorImage m1, m2;
    make_pair(m1, m2, 200, 150, 3);
    std::string why;
    const NoiseCurve rgb = estimate_noise_curve(m1.view(), m2.view(), why);
    REQUIRE(!rgb.empty());
    ColorImage b2 = m2;
    for (int y = 0; y < b2.height; ++y)
        for (int x = 0; x < b2.width; ++x) std::swap(b2.at(x, y)[0], b2.at(x, y)[2]);
    ColorView v2 = b2.view();
    v2.order = ChannelOrder::BGR;
    const NoiseCurve mixed = estimate_noise_curve(m1.view(), v2, why);
    REQUIRE(!mixed.empty());
    CHECK(mixed.level == rgb.level);
    for (int c = 0; c < 3; ++c) CHECK(mixed.sigma[static_cast<std::size_t>(c)] == rgb.sigma[static_cast<std::size_t>(c)]);
}

TEST_CASE("estimate_noise_curve: frames it cannot use give an empty curve and the reason") {
    std::string why;
    ColorImage a(64, 48), b(64, 40), white(64, 48), tiny(12, 12);
    SUBCASE("sizes differ") {
        CHECK(estimate_noise_curve(a.view(), b.view(), why).empty());
        CHECK(why.find("one size") != std::string::npos);
    }
    SUBCASE("an empty frame") {
        CHECK(estimate_noise_curve(ColorView{}, a.view(), why).empty());
        CHECK(!why.empty());
    }
    SUBCASE("smaller than a window") {
        CHECK(estimate_noise_curve(tiny.view(), tiny.view(), why).empty());
        CHECK(why.find("13x13") != std::string::npos);
    }
    SUBCASE("all clipped: white, black") {
        for (int y = 0; y < 48; ++y)
            for (int x = 0; x < 64; ++x) std::fill(white.at(x, y), white.at(x, y) + 3, std::uint8_t{255});
        CHECK(estimate_noise_curve(white.view(), white.view(), why).empty());
        CHECK(why.find("too few") != std::string::npos);
        CHECK(estimate_noise_curve(a.view(), a.view(), why).empty()); // zeros
        CHECK(why.find("too few") != std::string::npos);
    }
}

TEST_CASE("PoolingRatios: independent, snapped to 1 within 8%, validated") {
    PoolingRatios r;
    CHECK(r.independent());
    CHECK(r.validate().empty());
    r.sharp = {0.95f, 1.04f, 0.93f};
    r.diagonal[1] = 1.07f;
    CHECK(!r.independent());
    CHECK(r.snapped().independent()); // all within 8%: independent pixels
    r.line[2] = 0.9f;
    CHECK(r.snapped() == r); // one beyond: kept as measured
    r.line[2] = 0.0f;
    CHECK(std::string(r.invalid_key()) == "line_ratio");
    CHECK(r.validate().find("line_ratio") != std::string::npos);
    NoiseCurve c = NoiseCurve::default_sensor();
    c.pooling = r;
    CHECK(c.validate().find("line_ratio") != std::string::npos);
    CHECK(NoiseModel::fit(c).pooling == PoolingRatios{}); // an invalid curve fits nothing
    c.pooling.line[2] = 0.5f;
    CHECK(NoiseModel::fit(c).pooling == c.pooling);
}
