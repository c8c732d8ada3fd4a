// SPDX-License-Identifier: MIT
// HSV and hue-saturation plane on known colors.
#include "rfcam/pipeline/hsv.hpp"

#include <doctest/doctest.h>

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
