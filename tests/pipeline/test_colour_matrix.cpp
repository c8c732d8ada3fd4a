// SPDX-License-Identifier: MIT
// The camera's colour matrix taken out of its frames (ColourUnmixer).
#include "rfcam/pipeline/colour_matrix.hpp"
#include "rfcam/pipeline/params.hpp"

#include <cmath>
#include <doctest/doctest.h>

using namespace rfcam;

namespace {

// The Raspberry Pi IMX296 tuning's matrix at 5600 K.
const ColourMatrix kTuning{{{2.046, -0.748, -0.298}, {-0.363, 1.990, -0.627}, {-0.093, -0.465, 1.559}}};

} // namespace

TEST_CASE("colour matrix: inverse, parsing and validation") {
    double det = 0.0;
    const ColourMatrix inv = colour_matrix_inverse(kTuning, det);
    CHECK(det == doctest::Approx(5.17864).epsilon(1e-5));
    for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) {
            double v = 0.0;
            for (int k = 0; k < 3; ++k) v += kTuning[r][k] * inv[k][c];
            CHECK(v == doctest::Approx(r == c ? 1.0 : 0.0).epsilon(1e-12));
        }
    ColourMatrix m{};
    REQUIRE(parse_colour_matrix("2.046,-0.748,-0.298,-0.363,1.990,-0.627,-0.093,-0.465,1.559", m).empty());
    CHECK(m == kTuning);
    CHECK(parse_colour_matrix("1,0,0,0,1,0,0,0", m) == "colour matrix: 8 numbers (expected nine, row-major, separated by commas)");
    CHECK(parse_colour_matrix("1,0,0,0,1,0,0,0,1,0", m) ==
          "colour matrix: more than nine numbers (expected nine, row-major, separated by commas)");
    CHECK(parse_colour_matrix("1,0,0,0,x,0,0,0,1", m).find("colour matrix: entry 5 'x' is not a number") == 0);
    CHECK(parse_colour_matrix("1,0,0,0,1,0,0,0,", m).find("entry 9 '' is not a number") != std::string::npos);
    CHECK(parse_colour_matrix("", m).find("entry 1 '' is not a number") != std::string::npos);
    CHECK(m == kTuning); // untouched by the failures
    CameraColour c;
    CHECK(c.identity());
    CHECK(c.validate().empty());
    c.ccm = {{{1, 1, 0}, {1, 1, 0}, {0, 0, 1}}};
    CHECK(c.validate() == "colour matrix is singular (determinant 0)");
    c.ccm = kTuning;
    c.ccm[1][2] = 9.0;
    CHECK(c.validate() == "colour matrix entry 2,3 is 9 (expected -8..8)");
    c.ccm = kTuning;
    c.tone = OutputTone::Gamma;
    c.gamma = 0.0;
    CHECK(c.validate() == "tone gamma is 0 (expected 0.1..10)");
    OutputTone t;
    CHECK(parse_output_tone("linear", t));
    CHECK(t == OutputTone::Linear);
    CHECK_FALSE(parse_output_tone("log", t));
    CHECK(std::string(output_tone_name(OutputTone::Srgb)) == "srgb");
}

TEST_CASE("colour matrix: unmixing gives back the camera RGB the matrix was applied to") {
    for (OutputTone tone : {OutputTone::Srgb, OutputTone::Gamma, OutputTone::Linear}) {
        CAPTURE(output_tone_name(tone));
        CameraColour colour;
        colour.ccm = kTuning;
        colour.tone = tone;
        ColourUnmixer u;
        REQUIRE(u.configure(colour).empty());
        CHECK(u.active());
        // Camera RGB (white-balanced raw, linear) over a grid, through the matrix and the tone curve, then back.
        const int n = 12;
        ColorImage in(n * n, n), want(n * n, n);
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n * n; ++x) {
                const double raw[3] = {0.05 + 0.07 * (x % n), 0.05 + 0.07 * (x / n), 0.05 + 0.07 * y};
                for (int c = 0; c < 3; ++c) {
                    const double out = kTuning[c][0] * raw[0] + kTuning[c][1] * raw[1] + kTuning[c][2] * raw[2];
                    in.at(x, y)[c] = static_cast<std::uint8_t>(std::lround(colour.encode(out)));
                    want.at(x, y)[c] = static_cast<std::uint8_t>(std::lround(colour.encode(raw[c])));
                }
            }
        ColorImage got;
        u.apply(in.view(), got);
        REQUIRE(got.width == in.width);
        int worst = 0, kept = 0;
        for (int y = 0; y < n; ++y)
            for (int x = 0; x < n * n; ++x) {
                const std::uint8_t* i = in.at(x, y);
                if (i[0] == 255 || i[1] == 255 || i[2] == 255) {
                    // Clipped by the camera: clipped in every channel.
                    for (int c = 0; c < 3; ++c) CHECK(got.at(x, y)[c] == 255);
                    continue;
                }
                bool in_range = true; // the matrix gave a code in 0..254 in every channel (no clipping at 0)
                for (int c = 0; c < 3; ++c) {
                    const double out = kTuning[c][0] * (0.05 + 0.07 * (x % n)) + kTuning[c][1] * (0.05 + 0.07 * (x / n)) +
                                       kTuning[c][2] * (0.05 + 0.07 * y);
                    in_range = in_range && out > 0.0;
                }
                if (!in_range) continue;
                ++kept;
                for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(got.at(x, y)[c] - want.at(x, y)[c]));
            }
        CHECK(kept > 300);
        // The 8-bit codes of the mixed frame carry the rounding: a code or two where a channel is much darker
        // than the one mixed into it.
        CHECK(worst <= (tone == OutputTone::Linear ? 2 : 4));
    }
}

TEST_CASE("colour matrix: the identity passes the frame through, channel order and all") {
    ColourUnmixer u;
    REQUIRE(u.configure(CameraColour{}).empty());
    CHECK_FALSE(u.active());
    const std::uint8_t bgr[12] = {10, 20, 30, 255, 0, 7, 1, 2, 3, 90, 80, 70};
    ColorView v{bgr, 2, 2, 6, ChannelOrder::BGR};
    ColorImage out;
    u.apply(v, out);
    CHECK(out.at(0, 0)[0] == 30);
    CHECK(out.at(0, 0)[2] == 10);
    CHECK(out.at(1, 0)[0] == 7);
    CHECK(out.at(1, 0)[2] == 255);
    CHECK(out.at(1, 1)[1] == 80);
    CameraColour bad;
    bad.ccm[0][0] = NAN;
    CHECK(u.configure(bad) == "colour matrix entry 1,1 is nan (expected -8..8)");
    CHECK_FALSE(u.active()); // the old configuration stays
}

TEST_CASE("ring chroma: the two-shot thresholds in units of the ring's chroma as the camera sees it") {
    TwoShotParams p = TwoShotParams::noise_aware();
    CHECK(p.ring_chroma == 1.0f);
    CHECK(p.thresholds().low == p.hysteresis.low);
    CHECK(p.thresholds().high == p.hysteresis.high);
    p.ring_chroma = 0.5f;
    CHECK(p.thresholds().low == doctest::Approx(0.02));
    CHECK(p.thresholds().high == doctest::Approx(0.06));
    // Each LED at saturation S and a common value: chroma V S over the ring's white N V (1 - S / 2).
    CHECK(ring_chroma_from_saturation(1.0) == 1.0f);
    CHECK(ring_chroma_from_saturation(0.8) == doctest::Approx(0.8 / 1.2));
    CHECK(ring_chroma_from_saturation(0.0) == 0.0f);
    CHECK(ring_chroma_from_saturation(1.7) == 1.0f);
}
