// SPDX-License-Identifier: MIT
// Ground truth: edges on the near side of depth steps, labelled with the LED on the shadow side.
#include "card_scene.hpp"
#include "rfcam/rig/ground_truth.hpp"

#include <doctest/doctest.h>

using namespace rfcam;
using namespace rfcam::sim;

TEST_CASE("a card's contour is the ground-truth edge, labelled 1 + the LED along its outward normal") {
    const int x0 = 100, x1 = 220, y0 = 70, y1 = 170;
    const Scene s = test::card_scene(320, 240, x0, x1, y0, y1, 400.0f, 600.0f);
    const RingModel ring = RingModel::regular(8);
    GroundTruth gt;
    REQUIRE(compute_ground_truth(s, ring, gt).empty());
    REQUIRE(gt.shadows.size() == 8);
    int edges = 0;
    for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x) {
            const bool on_contour = (x >= x0 && x <= x1 && y >= y0 && y <= y1) &&
                                    (x == x0 || x == x1 || y == y0 || y == y1);
            CHECK_MESSAGE((gt.edges.at(x, y) == 255) == on_contour, "pixel ", x, ",", y);
            CHECK((gt.labels.at(x, y) != 0) == on_contour);
            edges += on_contour;
        }
    CHECK(edges == 2 * (x1 - x0 + 1) + 2 * (y1 - y0 - 1));
    const int cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
    // Right edge: normal +x (0 deg) -> LED 0 -> label 1; bottom: 90 -> LED 2; left: LED 4; top: LED 6.
    CHECK(gt.labels.at(x1, cy) == 1);
    CHECK(gt.labels.at(cx, y1) == 3);
    CHECK(gt.labels.at(x0, cy) == 5);
    CHECK(gt.labels.at(cx, y0) == 7);
    CHECK(gt.normal_deg.at(x1, cy) == doctest::Approx(0.0));
    CHECK(gt.normal_deg.at(cx, y0) == doctest::Approx(270.0));
    CHECK(gt.normal_deg.at(cx, cy) == -1.0f);
    // Corners point diagonally: the top-right corner's normal is 315 deg (LED 7).
    CHECK(gt.labels.at(x1, y0) == 8);
    const double len = s.camera.focal_px * 30.0 * (1.0 / 400.0 - 1.0 / 600.0);
    CHECK(gt.shadow_width_px.at(x1, cy) == doctest::Approx(len).epsilon(1e-4));
}

TEST_CASE("steps too small to cast a one-pixel shadow are not edges") {
    // f*r*(1/Z1 - 1/Z2) = 352 * 30 * (1/595 - 1/600) = 0.15 px.
    const Scene s = test::card_scene(320, 240, 100, 220, 70, 170, 595.0f, 600.0f);
    GroundTruth gt;
    REQUIRE(compute_ground_truth(s, RingModel::regular(8), gt).empty());
    for (int y = 0; y < 240; ++y)
        for (int x = 0; x < 320; ++x) CHECK(gt.edges.at(x, y) == 0);
}

TEST_CASE("shadow masks follow 1/z(s) = 1/Z + s/(f r) in every LED direction, including odd angles") {
    // A point-like occluder (one pixel) at half the wall's depth: LED i's
    // shadow is a segment from it in direction -u_i of length f*r*(1/Z1 - 1/Z2).
    const int w = 200, h = 200;
    Scene s = test::card_scene(w, h, 100, 100, 100, 100, 300.0f, 600.0f);
    RingModel ring = RingModel::regular(7, 20.0); // 51.4 deg steps: not on the pixel grid
    GroundTruth gt;
    REQUIRE(compute_ground_truth(s, ring, gt).empty());
    const double len = s.camera.focal_px * 20.0 * (1.0 / 300.0 - 1.0 / 600.0); // 8.3 px
    for (int i = 0; i < 7; ++i) {
        CAPTURE(i);
        const Vec2 u = direction_of(ring.rig.leds[static_cast<std::size_t>(i)].angle_deg);
        int count = 0;
        double far = 0.0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x)
                if (gt.shadows[static_cast<std::size_t>(i)].at(x, y)) {
                    ++count;
                    const double dx = x - 100, dy = y - 100;
                    const double along = -(dx * u.x + dy * u.y);
                    CHECK(along > 0.0);                                    // away from the LED
                    CHECK(std::abs(dx * u.y - dy * u.x) < 1.0);            // on the line (within a pixel)
                    far = std::max(far, along);
                }
        CHECK(count >= 4); // one pixel per major-axis step along the line
        CHECK(far < len + 1.0);
        CHECK(far > len - 2.0);
    }
}
