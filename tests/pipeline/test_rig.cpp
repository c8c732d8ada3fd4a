// SPDX-License-Identifier: MIT
// Rig geometry conventions: directions, angle arithmetic, shadow hues, validation.
#include "rfcam/pipeline/rig.hpp"

#include <cmath>
#include <doctest/doctest.h>

using namespace rfcam;

TEST_CASE("image-axis directions: 0 is +x (right), 90 is +y (down)") {
    CHECK(direction_of(0).x == doctest::Approx(1.0));
    CHECK(direction_of(0).y == doctest::Approx(0.0));
    CHECK(direction_of(90).x == doctest::Approx(0.0).epsilon(1e-12));
    CHECK(direction_of(90).y == doctest::Approx(1.0));
    CHECK(angle_of({0, -1}) == doctest::Approx(270.0));
    CHECK(angle_of({-1, 0}) == doctest::Approx(180.0));
}

TEST_CASE("angle arithmetic wraps") {
    CHECK(wrap_deg(-45) == doctest::Approx(315));
    CHECK(wrap_deg(720) == doctest::Approx(0));
    CHECK(angle_distance_deg(350, 10) == doctest::Approx(20));
    CHECK(angle_distance_deg(0, 180) == doctest::Approx(180));
    CHECK(angle_distance_deg(90, 90) == doctest::Approx(0));
}

TEST_CASE("regular rig and nearest LED") {
    const Rig r = Rig::regular(8);
    REQUIRE(r.size() == 8);
    CHECK(r.leds[3].angle_deg == doctest::Approx(135));
    CHECK(r.leds[3].hue_deg == doctest::Approx(135));
    CHECK(r.nearest_led(100) == 2);
    CHECK(r.nearest_led(350) == 0);
    CHECK(r.nearest_led(200) == 4);
    CHECK(r.validate().empty());
}

TEST_CASE("shadow hue is the mean hue of the half ring on the normal's side") {
    const Rig r8 = Rig::regular(8);
    for (int j = 0; j < 8; ++j) {
        CAPTURE(j);
        CHECK(angle_distance_deg(r8.shadow_hue_deg(direction_of(45.0 * j)), 45.0 * j) < 1e-9);
    }
    // Two LEDs: the shadow on LED 1's side is lit by LED 1 alone.
    const Rig r2 = Rig::regular(2);
    CHECK(angle_distance_deg(r2.shadow_hue_deg(direction_of(180)), 180) < 1e-9);
    // Feris et al.'s rig: red 0, green 135, blue 225 degrees. The shadow cast
    // by the red LED (normal 180) is lit by green and blue: cyan.
    Rig feris;
    feris.leds = {{0, 0}, {135, 120}, {225, 240}};
    CHECK(angle_distance_deg(feris.shadow_hue_deg(direction_of(180)), 180) < 1e-9);
    // An arbitrary hue assignment: shadow hue follows the hues, not the angles.
    Rig shifted = Rig::regular(4);
    for (auto& l : shifted.leds) l.hue_deg += 30;
    CHECK(angle_distance_deg(shifted.shadow_hue_deg(direction_of(90)), 120) < 1e-9);
}

TEST_CASE("rig validation names the problem") {
    Rig r;
    CHECK(r.validate().find("at least 2") != std::string::npos);
    r.leds = {{0, 0}, {360, 90}};
    CHECK(r.validate().find("same angle") != std::string::npos);
    r.leds = {{0, 0}, {std::nan(""), 90}};
    CHECK(r.validate().find("finite") != std::string::npos);
}
