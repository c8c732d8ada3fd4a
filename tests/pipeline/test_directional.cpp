// SPDX-License-Identifier: MIT
// Direction-aligned Sobel, non-maximum suppression and traversal steps.
#include "rfcam/pipeline/directional.hpp"

#include <doctest/doctest.h>

using namespace rfcam;

namespace {
/// A vertical step: shadow (1.0) for x < x0, object (0.2) for x >= x0.
Plane<float> vertical_step(int w, int h, int x0, float shadow = 1.0f, float object = 0.2f) {
    Plane<float> p(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) p.at(x, y) = x < x0 ? shadow : object;
    return p;
}
} // namespace

TEST_CASE("sobel is scaled so that a step of height d gives d") {
    const Plane<float> c = vertical_step(9, 7, 4);
    Plane<float> gx(9, 7), gy(9, 7);
    sobel(c.view(), gx.view(), gy.view());
    CHECK(gx.at(3, 3) == doctest::Approx(-0.8));
    CHECK(gx.at(4, 3) == doctest::Approx(-0.8));
    CHECK(gx.at(2, 3) == doctest::Approx(0.0));
    CHECK(gx.at(5, 3) == doctest::Approx(0.0));
    CHECK(gy.at(4, 3) == doctest::Approx(0.0));
    // Replicated border: no response at the image edge of a flat region.
    CHECK(gx.at(0, 0) == doctest::Approx(0.0));
}

TEST_CASE("NMS keeps the object-side pixel of a sharp step, along the normal only") {
    // Shadow on the left, object from x = 4: the edge's outward normal is -x.
    const Plane<float> c = vertical_step(9, 7, 4);
    Plane<float> gx(9, 7), gy(9, 7), m(9, 7), out(9, 7);
    sobel(c.view(), gx.view(), gy.view());
    directional_nms(gx.view(), gy.view(), direction_of(180), m.view(), out.view());
    for (int y = 1; y < 6; ++y) {
        CHECK(out.at(4, y) == doctest::Approx(0.8));
        CHECK(out.at(3, y) == 0.0f);
        CHECK(out.at(5, y) == 0.0f);
    }
    CHECK(out.at(4, 0) == 0.0f); // image border is never an edge
    // The opposite normal sees a positive transition: nothing.
    directional_nms(gx.view(), gy.view(), direction_of(0), m.view(), out.view());
    for (int y = 0; y < 7; ++y)
        for (int x = 0; x < 9; ++x) CHECK(out.at(x, y) == 0.0f);
    // A diagonal normal still finds the step, weaker by cos 45.
    directional_nms(gx.view(), gy.view(), direction_of(135), m.view(), out.view());
    CHECK(out.at(4, 3) == doctest::Approx(0.8 * 0.70710678).epsilon(1e-5));
    CHECK(out.at(3, 3) == 0.0f);
}

TEST_CASE("traversal steps land on the 3x3 ring") {
    const Vec2 s0 = traversal_step(direction_of(0));
    CHECK(s0.x == doctest::Approx(1));
    CHECK(s0.y == doctest::Approx(0).epsilon(1e-12));
    const Vec2 s45 = traversal_step(direction_of(45));
    CHECK(s45.x == doctest::Approx(1));
    CHECK(s45.y == doctest::Approx(1));
    const Vec2 s30 = traversal_step(direction_of(30));
    CHECK(s30.x == doctest::Approx(1));
    CHECK(s30.y == doctest::Approx(0.57735).epsilon(1e-4));
    int qx, qy;
    CHECK(step_pixel(10, 10, 5, 5, s45, 2, qx, qy));
    CHECK(qx == 7);
    CHECK(qy == 7);
    CHECK_FALSE(step_pixel(10, 10, 8, 5, s0, 2, qx, qy));
}
