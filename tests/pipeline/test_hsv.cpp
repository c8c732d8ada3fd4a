// SPDX-License-Identifier: MIT
// HSV and hue-saturation plane on known colors.
#include "rfcam/pipeline/hsv.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace rfcam;

TEST_CASE("primary and secondary colors") {
    struct Case {
        float r, g, b, h, s, v;
    } cases[] = {
        {1, 0, 0, 0, 1, 1},     {0, 1, 0, 120, 1, 1},   {0, 0, 1, 240, 1, 1}, {1, 1, 0, 60, 1, 1},
        {0, 1, 1, 180, 1, 1},   {1, 0, 1, 300, 1, 1},   {0.5f, 0.5f, 0.5f, 0, 0, 0.5f},
        {0, 0, 0, 0, 0, 0},     {1, 0.5f, 0, 30, 1, 1}, {0.2f, 0.4f, 0.4f, 180, 0.5f, 0.4f},
    };
    for (const Case& c : cases) {
        CAPTURE(c.r);
        CAPTURE(c.g);
        CAPTURE(c.b);
        const Hsv x = rgb_to_hsv(c.r, c.g, c.b);
        CHECK(x.h == doctest::Approx(c.h).epsilon(1e-4));
        CHECK(x.s == doctest::Approx(c.s).epsilon(1e-4));
        CHECK(x.v == doctest::Approx(c.v).epsilon(1e-6));
    }
}

TEST_CASE("hue-saturation plane point") {
    const HsPoint p = hs_point({90.0f, 0.5f, 1.0f});
    CHECK(p.x == doctest::Approx(0.0).epsilon(1e-6));
    CHECK(p.y == doctest::Approx(0.5));
    const HsPoint q = hs_point({180.0f, 1.0f, 1.0f});
    CHECK(q.x == doctest::Approx(-1.0));
}

TEST_CASE("HsvPlanes reads both channel orders") {
    const std::uint8_t px[6] = {255, 0, 0, 0, 0, 255};
    ColorView rgb{px, 2, 1, 6, ChannelOrder::RGB};
    ColorView bgr{px, 2, 1, 6, ChannelOrder::BGR};
    HsvPlanes a, b;
    a.compute(rgb);
    b.compute(bgr);
    CHECK(a.h.at(0, 0) == doctest::Approx(0));
    CHECK(a.h.at(1, 0) == doctest::Approx(240));
    CHECK(b.h.at(0, 0) == doctest::Approx(240));
    CHECK(b.h.at(1, 0) == doctest::Approx(0));
}

TEST_CASE("light_sharper: the broad pooling on a uniform field, the sharp one on a strong one-pixel shadow") {
    const NoiseAware k; // significance 3: sig2 = 9
    // Each channel's variance nv / 3: the chroma's noise is then the same in every direction,
    // nv / 2 per axis (the trace nv), and the margin is |c|^2 - 9 nv.
    const float nv = 0.01f;
    const float cv[3] = {nv / 3.0f, nv / 3.0f, nv / 3.0f};
    // The 3x3 sums as the extractor takes them: (1 2 1) x (1 2 1) of a and b, (1 4 1) x (1 4 1) of the variances.
    auto sums = [](const float p[3][3], float mid) {
        float col[3];
        for (int x = 0; x < 3; ++x) col[x] = (p[0][x] + mid * p[1][x]) + p[2][x];
        return (col[0] + mid * col[1]) + col[2];
    };
    const float flat[3][3] = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
    float sv[3];
    for (int c = 0; c < 3; ++c) sv[c] = sums(flat, 4.0f) * cv[c];
    SUBCASE("uniform chroma: the broad pooling, its lower noise the larger margin") {
        const float a = 0.3f;
        const float pa[3][3] = {{a, a, a}, {a, a, a}, {a, a, a}};
        const LightEstimate e = light_sharper(sums(pa, 2.0f), 0.0f, sv, a, 0.0f, cv, k);
        CHECK(e.a == doctest::Approx(a));
        CHECK(e.b == 0.0f);
        CHECK(e.confidence == doctest::Approx(std::sqrt(a * a - 9.0f * nv * 36.0f / 256.0f)));
    }
    // A vertical shadow one pixel wide of chroma a: the broad estimate is a/2 with variance
    // nv 36/256, the sharp one 7a/9 with variance nv 596/1296; the sharp one has the larger margin
    // (e) once a^2 > 8.1 nv, the broad one is significant from a^2 > 5.1 nv.
    auto ridge = [&](float a) {
        const float pa[3][3] = {{0, a, 0}, {0, a, 0}, {0, a, 0}};
        return light_sharper(sums(pa, 2.0f), 0.0f, sv, a, 0.0f, cv, k);
    };
    const float vb = nv * 36.0f / 256.0f, vs = nv * 596.0f / 1296.0f;
    SUBCASE("a one-pixel shadow well above the noise: the sharp pooling keeps 7/9 of it") {
        const float a = 0.6f; // a^2 = 36 nv
        const LightEstimate e = ridge(a);
        CHECK(e.a == doctest::Approx(a * 7.0f / 9.0f));
        CHECK(e.confidence == doctest::Approx(std::sqrt(a * a * 49.0f / 81.0f - 9.0f * vs)));
        CHECK(e.confidence > std::sqrt(a * a / 4.0f - 9.0f * vb)); // more than the broad estimate's
    }
    SUBCASE("the same shadow near the noise: only the broad pooling is significant") {
        const float a = std::sqrt(6.5f * nv);
        const LightEstimate e = ridge(a);
        REQUIRE(a * a * 49.0f / 81.0f < 9.0f * vs); // the sharp estimate is not significant
        CHECK(e.a == doctest::Approx(a / 2.0f));
        CHECK(e.confidence == doctest::Approx(std::sqrt(a * a / 4.0f - 9.0f * vb)));
    }
    // The lines through the centre of the same ridge: the vertical one holds it whole, a with
    // variance nv / 3 (margin a^2 - line_sig2 nv / 3, line_sig2 = 9 + ln 4: the longest of four lines
    // is tested); the horizontal and diagonal ones a / 3.
    REQUIRE(k.line_sig2() == doctest::Approx(9.0 + std::log(4.0)));
    const float lv = k.line_sig2() * nv / 3.0f;
    auto ridge_sum = [&](float a) {
        const float pa[3][3] = {{0, a, 0}, {0, a, 0}, {0, a, 0}};
        return sums(pa, 2.0f);
    };
    auto lines_of = [&](float a) {
        LightLines l;
        for (int i = 0; i < 4; ++i) {
            l.la[i] = i == 1 ? 3.0f * a : a;
            for (int c = 0; c < 3; ++c) l.lv[i][c] = 3.0f * cv[c];
        }
        return l;
    };
    SUBCASE("lines: the one along a one-pixel shadow keeps all of it, at a third of the variance") {
        const float a = 0.6f;
        const LightLines l = lines_of(a);
        const LightEstimate e = light_sharper(ridge_sum(a), 0.0f,
                                              sv, a, 0.0f, cv, k, &l);
        CHECK(e.a == doctest::Approx(a));
        CHECK(e.b == 0.0f);
        CHECK(e.confidence == doctest::Approx(std::sqrt(a * a - lv)));
        CHECK(e.confidence > ridge(a).confidence);
    }
    SUBCASE("lines: a one-pixel shadow that no 3x3 pooling finds significant") {
        const float a = std::sqrt(4.0f * nv);
        const LightLines l = lines_of(a);
        REQUIRE(ridge(a).confidence == 0.0f); // neither the broad nor the sharp estimate
        const LightEstimate e = light_sharper(ridge_sum(a), 0.0f,
                                              sv, a, 0.0f, cv, k, &l);
        CHECK(e.a == doctest::Approx(a));
        CHECK(e.confidence == doctest::Approx(std::sqrt(4.0f * nv - lv)).epsilon(1e-4));
        NoiseAware off = k;
        off.lines = false; // TwoShotParams::line_pooling
        CHECK(light_sharper(ridge_sum(a), 0.0f, sv, a, 0.0f, cv, off, &l)
                  .confidence == 0.0f);
    }
    SUBCASE("lines: a uniform field keeps the broad pooling (its variance is the lowest)") {
        const float a = 0.3f;
        const float pa[3][3] = {{a, a, a}, {a, a, a}, {a, a, a}};
        LightLines l;
        for (int i = 0; i < 4; ++i) {
            l.la[i] = 3.0f * a;
            for (int c = 0; c < 3; ++c) l.lv[i][c] = 3.0f * cv[c];
        }
        const LightEstimate e = light_sharper(sums(pa, 2.0f), 0.0f, sv, a, 0.0f, cv, k, &l);
        CHECK(e.confidence == doctest::Approx(std::sqrt(a * a - 9.0f * nv * 36.0f / 256.0f)));
    }
    SUBCASE("nothing significant: no chroma, confidence 0") {
        const float a = 0.01f;
        const float pa[3][3] = {{0, a, 0}, {0, a, 0}, {0, a, 0}};
        const LightEstimate e = light_sharper(sums(pa, 2.0f), 0.0f, sv, a, 0.0f, cv, k);
        CHECK(e.a == 0.0f);
        CHECK(e.b == 0.0f);
        CHECK(e.confidence == 0.0f);
    }
}

TEST_CASE("light_margin: the noise of each direction of the chroma plane, from the channels' variances") {
    const NoiseAware k; // sig2 = 9
    SUBCASE("equal channel variances: |c|^2 - sig2 trace, in every direction") {
        const float p[3] = {0.004f, 0.004f, 0.004f}; // trace 0.012
        for (float deg : {0.0f, 40.0f, 90.0f, 200.0f}) {
            const float a = 0.5f * std::cos(deg * 0.0174533f), b = 0.5f * std::sin(deg * 0.0174533f);
            CHECK(light_margin(a, b, p, k) == doctest::Approx(0.25f - 9.0f * 0.012f).epsilon(1e-5));
        }
    }
    // A saturated red surface: R bright and precise, G and B dark and noisy. The chroma's
    // variance is p + P / 2 along a (red) and 3 P / 2 along b; the trace p + 2 P.
    const float p = 0.001f, P = 0.01f;
    const float pv[3] = {p, P, P};
    SUBCASE("along the precise direction a smaller chroma is significant") {
        const float a = 0.35f;
        CHECK(light_margin(a, 0.0f, pv, k) == doctest::Approx(a * a - 18.0f * (p + P / 2.0f)).epsilon(1e-5));
        CHECK(light_margin(a, 0.0f, pv, k) > 0.0f);
        CHECK(a * a - 9.0f * (p + 2.0f * P) < 0.0f); // the trace alone would call it noise
    }
    SUBCASE("along the noisy direction the same chroma is not") {
        const float b = 0.35f;
        CHECK(light_margin(0.0f, b, pv, k) == doctest::Approx(b * b - 18.0f * 1.5f * P).epsilon(1e-5));
        CHECK(light_margin(0.0f, b, pv, k) < 0.0f);
    }
    SUBCASE("two channels clipped (no variance, no information): no margin") {
        const float one[3] = {0.002f, 0.0f, 0.0f};
        CHECK(light_margin(0.4f, 0.0f, one, k) == 0.0f);
        const float none[3] = {0.0f, 0.0f, 0.0f};
        CHECK(light_margin(0.4f, 0.3f, none, k) == 0.0f);
    }
    SUBCASE("no chroma: no margin") {
        CHECK(light_margin(0.0f, 0.0f, pv, k) <= 0.0f);
    }
}

TEST_CASE("NoiseAware::from: the lines' threshold is the significance's, corrected for the longest of four") {
    TwoShotParams p = TwoShotParams::noise_aware();
    p.significance = 2.5f;
    const NoiseAware k = NoiseAware::from(p);
    CHECK(k.sig2 == doctest::Approx(6.25));
    CHECK(k.line_sig2() == doctest::Approx(6.25 + std::log(4.0)));
    CHECK(k.lines);
    p.line_pooling = false;
    CHECK_FALSE(NoiseAware::from(p).lines);
}
