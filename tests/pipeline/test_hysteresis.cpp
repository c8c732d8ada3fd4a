// SPDX-License-Identifier: MIT
// Hysteresis keeps weak candidates only when 8-connected to a strong one.
#include "rfcam/pipeline/hysteresis.hpp"

#include <doctest/doctest.h>

using namespace rfcam;

TEST_CASE("weak chains survive through a strong pixel, isolated weak ones do not") {
    Plane<std::uint8_t> labels(8, 6, 0);
    Plane<float> strength(8, 6, 0.0f);
    auto set = [&](int x, int y, std::uint8_t l, float s) { labels.at(x, y) = l, strength.at(x, y) = s; };
    // A diagonal chain: strong at (1,1), weak at (2,2), (3,3) (8-connected).
    set(1, 1, 3, 0.9f);
    set(2, 2, 3, 0.3f);
    set(3, 3, 4, 0.3f);
    // An isolated weak pair.
    set(6, 0, 1, 0.3f);
    set(6, 1, 1, 0.3f);
    // A candidate below low next to the strong pixel: dropped, and it breaks nothing.
    set(0, 1, 2, 0.05f);
    HysteresisScratch scratch;
    hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch);
    CHECK(labels.at(1, 1) == 3);
    CHECK(labels.at(2, 2) == 3);
    CHECK(labels.at(3, 3) == 4);
    CHECK(strength.at(3, 3) == doctest::Approx(0.3));
    CHECK(labels.at(6, 0) == 0);
    CHECK(labels.at(6, 1) == 0);
    CHECK(strength.at(6, 1) == 0.0f);
    CHECK(labels.at(0, 1) == 0);
    // Running again on the result changes nothing (scratch is reused).
    hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch);
    CHECK(labels.at(3, 3) == 4);
}
