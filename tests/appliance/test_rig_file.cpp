// SPDX-License-Identifier: MIT
// Rig file parsing: defaults, extractor parameters and every kind of bad input.
#include "rig_file.hpp"

#include <doctest/doctest.h>

using namespace rfcam;

namespace {
std::string parse(const std::string& text, RigFile& r) { return parse_rig_toml(text, "rig.toml", r); }
const std::string kTwoLeds = "[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 180\nhue_deg = 180\n";
} // namespace

TEST_CASE("the shipped rig-8.toml is the paper's default") {
    RigFile r;
    REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", r).empty());
    REQUIRE(r.rig.size() == 8);
    for (int i = 0; i < 8; ++i) {
        CHECK(r.rig.leds[static_cast<std::size_t>(i)].angle_deg == doctest::Approx(45.0 * i));
        CHECK(r.rig.leds[static_cast<std::size_t>(i)].hue_deg == doctest::Approx(45.0 * i));
    }
    CHECK(r.params.single_shot.k == 5);
    CHECK(r.params.single_shot.min_saturation == doctest::Approx(0.3));
    CHECK(r.params.single_shot.hue_tolerance_deg == doctest::Approx(45));
    CHECK(r.params.two_shot.k == 1);
    CHECK(r.params.two_shot.hue_tolerance_deg == doctest::Approx(90));
}

TEST_CASE("extractor parameters are read and round-trip through rig_to_toml") {
    RigFile r;
    REQUIRE(parse(kTwoLeds + "[extractor]\nthin = false\n[extractor.two_shot]\nlow = 0.2\nhigh = 0.5\nk = 2\n"
                             "hs_plane = \"hexagon\"\ndark_floor = 6\nnormalize = true\n"
                             "[extractor.canny]\nlow = 10\nhigh = 20\naperture = 5\n",
                  r)
                .empty());
    CHECK(r.params.two_shot.hysteresis.low == doctest::Approx(0.2));
    CHECK(r.params.two_shot.k == 2);
    CHECK(r.params.two_shot.hs_plane == HsPlane::Hexagon);
    CHECK(r.params.single_shot.hs_plane == HsPlane::Hsv);
    CHECK(r.params.canny.aperture == 5);
    RigFile again;
    REQUIRE(parse(rig_to_toml(r, true), again).empty());
    CHECK(again.params.two_shot.hysteresis.high == doctest::Approx(0.5));
    CHECK(again.params.canny.low == doctest::Approx(10));
    CHECK(again.params.two_shot.hs_plane == HsPlane::Hexagon);
    CHECK(again.params.two_shot.dark_floor == doctest::Approx(6));
    CHECK_FALSE(again.params.thin);
    CHECK(again.params.two_shot.normalize);
    CHECK(r.params.single_shot.dark_floor == doctest::Approx(1));
    CHECK(again.rig.size() == 2);
}

TEST_CASE("bad rig files give one-line errors naming file, key and problem") {
    struct Case {
        std::string text, expect;
    } cases[] = {
        {"", "no [[led]]"},
        {"[[led]]\nangle_deg = 0\nhue_deg = 0\n", "at least 2"},
        {"colour = 3\n" + kTwoLeds, "unknown key 'colour'"},
        {kTwoLeds + "colour = 3\n", "unknown key 'led[1].colour'"},
        {"[[led]]\nangle_deg = 0\nhue = 0\n", "unknown key 'led[0].hue'"},
        {"[[led]]\nangle_deg = 0\n[[led]]\nangle_deg = 90\nhue_deg = 0\n", "led[0].hue_deg: missing"},
        {"[[led]]\nangle_deg = \"east\"\nhue_deg = 0\n", "led[0].angle_deg: expected a number"},
        {kTwoLeds + "[extractor.two_shot]\nk = 0\n", "extractor.two_shot.k: 0 is out of range"},
        {kTwoLeds + "[extractor.two_shot]\nk = 1.5\n", "expected an integer"},
        {kTwoLeds + "[extractor.single_shot]\nmin_saturation = 2\n", "out of range"},
        {kTwoLeds + "[extractor.two_shot]\nlow = 0.5\nhigh = 0.1\n", "must not exceed"},
        {kTwoLeds + "[extractor.fast]\nk = 1\n", "unknown key 'extractor.fast'"},
        {kTwoLeds + "[extractor.canny]\naperture = 4\n", "3, 5 or 7"},
        {kTwoLeds + "[extractor.two_shot]\nhs_plane = \"hsl\"\n", "expected \"hsv\" or \"hexagon\""},
        {kTwoLeds + "[extractor]\nthin = 1\n", "extractor.thin: expected true or false"},
        {kTwoLeds + "[extractor.two_shot]\ndark_floor = 0\n", "dark_floor: 0 is out of range"},
        {"extractor = 3\n" + kTwoLeds, "expected a table"},
        {"[[led]\nangle_deg = 0", "rig.toml: line 1"},
        {"led = 5\n", "expected [[led]] tables"},
        {"[[led]]\nangle_deg = 0\nhue_deg = 0\n[[led]]\nangle_deg = 360\nhue_deg = 0\n", "same angle_deg"},
        {"radius_mm = -1\n" + kTwoLeds, "radius_mm"},
        {std::string("\x01\x02\xff garbage"), "rig.toml"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.text);
        RigFile r;
        const std::string err = parse(c.text, r);
        CHECK(err.rfind("rig.toml: ", 0) == 0);
        CAPTURE(err);
        CHECK(err.find(c.expect) != std::string::npos);
        CHECK(err.find('\n') == std::string::npos);
    }
}

TEST_CASE("a missing rig file is named") {
    RigFile r;
    const std::string err = load_rig_file("/nonexistent/rig.toml", r);
    CHECK(err == "/nonexistent/rig.toml: cannot open rig file");
}
