// SPDX-License-Identifier: MIT
// Rig file parsing: defaults, extractor parameters and every kind of bad input.
#include "rig_file.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <fstream>
#include <sstream>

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
    // Its [noise] is a comment: the default sensor's curve, which the extractor assumes anyway.
    CHECK(r.noise.empty());
    const NoiseModel def = NoiseModel::fit(NoiseCurve::default_sensor());
    CHECK(r.params.two_shot.noise.c0 == def.c0);
    CHECK(r.params.two_shot.noise.c2 == def.c2);
}

TEST_CASE("the commented [noise] of rig-8.toml is the default sensor's curve") {
    std::ifstream in(RFCAM_SOURCE_DIR "/config/rig-8.toml");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string text = ss.str(), uncommented;
    const auto at = text.find("# [noise]");
    REQUIRE(at != std::string::npos);
    std::istringstream lines(text.substr(at));
    for (std::string line; std::getline(lines, line);) uncommented += line.substr(line.rfind("# ", 0) == 0 ? 2 : 0) + "\n";
    RigFile r;
    REQUIRE(parse(text.substr(0, at) + uncommented, r) == "");
    const NoiseCurve d = NoiseCurve::default_sensor();
    CHECK(r.noise.level == d.level);
    CHECK(r.noise.sigma == d.sigma);
    CHECK(r.noise.analog_gain == d.analog_gain);
}

TEST_CASE("[noise]: read, fitted for the two-shot extractor, and written back exactly") {
    RigFile r;
    REQUIRE(parse(kTwoLeds + "[noise]\nanalog_gain = 4.0\nlevel = [16, 64, 128, 224.5]\n"
                             "sigma_r = [3.8, 2.96, 2.55, 2.3]\nsigma_g = [3.9, 3.0, 2.6, 2.33]\n"
                             "sigma_b = [3.7, 2.9, 2.5, 2.31]\n",
                  r) == "");
    REQUIRE(r.noise.level.size() == 4);
    CHECK(r.noise.level[3] == 224.5f);
    CHECK(r.noise.sigma[1][1] == 3.0f);
    CHECK(r.noise.analog_gain == 4.0);
    const NoiseModel fit = NoiseModel::fit(r.noise);
    CHECK(r.params.two_shot.noise.c0 == fit.c0);
    CHECK(r.params.two_shot.noise.c1 == fit.c1);
    CHECK(std::sqrt(r.params.two_shot.noise.variance(0, 16.0f)) == doctest::Approx(3.8).epsilon(0.05));
    CHECK(r.params.two_shot_paper.hs_plane == HsPlane::Hsv); // the paper's method is not given the noise
    for (bool with_params : {false, true}) {
        CAPTURE(with_params);
        const std::string text = rig_to_toml(r, with_params);
        RigFile again;
        REQUIRE(parse(text, again) == "");
        CHECK(again.noise.level == r.noise.level);
        CHECK(again.noise.sigma == r.noise.sigma);
        CHECK(again.noise.analog_gain == r.noise.analog_gain);
        CHECK(again.params.two_shot.noise.c2 == fit.c2);
        CHECK(rig_to_toml(again, with_params) == text);
    }
    // The pooling ratios (a demosaic's correlation): read, carried into the extractor's model, written back.
    REQUIRE(parse(kTwoLeds + "[noise]\nlevel = [10, 100]\nsigma = [2.5, 1.25]\nsharp_ratio = [0.44, 0.58, 0.44]\n"
                             "line_ratio = [0.53, 0.69, 0.53]\ndiagonal_ratio = [0.43, 0.5, 0.43]\n",
                  r) == "");
    CHECK(r.noise.pooling.sharp[1] == 0.58f);
    CHECK(r.noise.pooling.diagonal[2] == 0.43f);
    CHECK(r.params.two_shot.noise.pooling == r.noise.pooling);
    {
        RigFile again;
        REQUIRE(parse(rig_to_toml(r, false), again) == "");
        CHECK(again.noise.pooling == r.noise.pooling);
    }
    // One curve for all three channels is written as `sigma`.
    REQUIRE(parse(kTwoLeds + "[noise]\nlevel = [10, 100]\nsigma = [2.5, 1.25]\n", r) == "");
    for (const auto& s : r.noise.sigma) CHECK(s == std::vector<float>{2.5f, 1.25f});
    CHECK(r.noise.analog_gain == 1.0);
    const std::string text = rig_to_toml(r, false);
    CHECK(text.find("\nsigma = [2.5, 1.25]\n") != std::string::npos);
    CHECK(text.find("sigma_r") == std::string::npos);
    CHECK(noise_to_toml(NoiseCurve{}).empty());
    // Without [noise]: nothing written, the default sensor assumed.
    REQUIRE(parse(kTwoLeds, r) == "");
    CHECK(r.noise.empty());
    CHECK(rig_to_toml(r, true).find("[noise]") == std::string::npos);
}

TEST_CASE("extractor parameters are read and round-trip through rig_to_toml") {
    RigFile r;
    REQUIRE(parse(kTwoLeds + "[extractor]\nthin = false\n[extractor.two_shot]\nlow = 0.2\nhigh = 0.5\nk = 2\n"
                             "significance = 2.5\nshrink = 1.5\nhue_tolerance_deg = 60\nline_pooling = false\n"
                             "chain_min_pixels = 12\nchain_elongation = 0.5\nchain_fraction = 0.9\nchain_reach = 2\n"
                             "chain_drop = 0.6\nchain_bridge_px = 3\nring_chroma = 0.45\n"
                             "[extractor.two_shot_paper]\nlow = 0.15\nhigh = 0.4\nk = 3\n"
                             "hs_plane = \"hexagon\"\ndark_floor = 6\nnormalize = true\nhue_tolerance_deg = 80\n"
                             "[extractor.canny]\nlow = 10\nhigh = 20\naperture = 5\n",
                  r)
                .empty());
    CHECK(r.params.two_shot.hysteresis.low == doctest::Approx(0.2));
    CHECK(r.params.two_shot.k == 2);
    CHECK(r.params.two_shot.significance == doctest::Approx(2.5));
    CHECK(r.params.two_shot.shrink == doctest::Approx(1.5));
    CHECK_FALSE(r.params.two_shot.line_pooling);
    CHECK(ExtractorParams{}.two_shot.line_pooling);
    CHECK(r.params.two_shot.hue_tolerance_deg == doctest::Approx(60));
    CHECK(r.params.two_shot.hs_plane == ExtractorParams{}.two_shot.hs_plane); // not the file's to set
    CHECK(r.params.two_shot.normalize == ExtractorParams{}.two_shot.normalize);
    CHECK(r.params.two_shot_paper.k == 3);
    CHECK(r.params.two_shot_paper.hs_plane == HsPlane::Hexagon);
    CHECK(r.params.two_shot_paper.hysteresis.high == doctest::Approx(0.4));
    CHECK(r.params.single_shot.hs_plane == HsPlane::Hsv);
    CHECK(r.params.canny.aperture == 5);
    RigFile again;
    REQUIRE(parse(rig_to_toml(r, true), again).empty());
    CHECK(again.params.two_shot.hysteresis.high == doctest::Approx(0.5));
    CHECK(again.params.two_shot.significance == doctest::Approx(2.5));
    CHECK(again.params.two_shot.shrink == doctest::Approx(1.5));
    CHECK(again.params.two_shot.k == 2);
    CHECK(again.params.two_shot.chains.min_pixels == 12);
    CHECK(again.params.two_shot.chains.elongation == doctest::Approx(0.5));
    CHECK(again.params.two_shot.chains.fraction == doctest::Approx(0.9));
    CHECK(again.params.two_shot.chains.reach == 2);
    CHECK(again.params.two_shot.chains.drop == doctest::Approx(0.6));
    CHECK(again.params.two_shot.chains.bridge_px == 3);
    CHECK_FALSE(again.params.two_shot.line_pooling);
    CHECK(r.ring_chroma_given);
    CHECK(again.params.two_shot.ring_chroma == doctest::Approx(0.45));
    CHECK(again.ring_chroma_given);
    CHECK(ExtractorParams{}.two_shot.ring_chroma == 1.0f);
    RigFile plain;
    REQUIRE(parse(kTwoLeds, plain).empty());
    CHECK_FALSE(plain.ring_chroma_given);
    CHECK(rig_to_toml(plain, true).find("ring_chroma") == std::string::npos); // 1 is not written: a calibration may set it
    // A calibration's value (not a round number) comes back bit for bit.
    plain.params.two_shot.ring_chroma = ring_chroma_from_saturation(0.8013);
    RigFile round;
    REQUIRE(parse(rig_to_toml(plain, true), round).empty());
    CHECK(round.params.two_shot.ring_chroma == plain.params.two_shot.ring_chroma);
    CHECK(ExtractorParams{}.two_shot.chains.bridge_px == 2); // the default reaches across one-pixel gaps
    CHECK(again.params.canny.low == doctest::Approx(10));
    CHECK(again.params.two_shot_paper.hs_plane == HsPlane::Hexagon);
    CHECK(again.params.two_shot_paper.dark_floor == doctest::Approx(6));
    CHECK(again.params.two_shot_paper.normalize);
    CHECK(again.params.two_shot_paper.k == 3);
    CHECK(again.params.two_shot_paper.hue_tolerance_deg == doctest::Approx(80));
    CHECK(again.params.two_shot_paper.hysteresis.low == doctest::Approx(0.15));
    CHECK_FALSE(again.params.thin);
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
        {kTwoLeds + "[extractor.two_shot_paper]\nhs_plane = \"hsl\"\n", "expected \"hsv\" or \"hexagon\""},
        {kTwoLeds + "[extractor.two_shot]\nhs_plane = \"hexagon\"\n",
         "extractor.two_shot.hs_plane: belongs in [extractor.two_shot_paper]"},
        {kTwoLeds + "[extractor.two_shot]\nnormalize = true\n", "extractor.two_shot.normalize: belongs in [extractor.two_shot_paper]"},
        {kTwoLeds + "[extractor.two_shot]\ndark_floor = 4\n", "extractor.two_shot.dark_floor: belongs in [extractor.two_shot_paper]"},
        {kTwoLeds + "[extractor.two_shot_paper]\nsignificance = 3\n", "unknown key 'extractor.two_shot_paper.significance'"},
        {kTwoLeds + "[extractor.two_shot]\nsignificance = -1\n", "extractor.two_shot.significance: -1 is out of range"},
        {kTwoLeds + "[extractor.two_shot]\nchain_reach = 0\n", "extractor.two_shot.chain_reach: 0 is out of range"},
        {kTwoLeds + "[extractor.two_shot]\nchain_drop = 1.5\n", "extractor.two_shot.chain_drop: 1.5 is out of range"},
        {kTwoLeds + "[extractor.two_shot]\nchain_bridge_px = 5\n", "extractor.two_shot.chain_bridge_px: 5 is out of range"},
        {kTwoLeds + "[extractor.two_shot]\nchain_bridge_px = 1\n", "extractor.two_shot.chain_bridge_px: must be 0 (off) or 2..4"},
        {kTwoLeds + "[extractor.two_shot]\nchain_min_pixels = 8.5\n", "extractor.two_shot.chain_min_pixels: expected an integer"},
        {kTwoLeds + "[extractor.two_shot_paper]\nchain_drop = 0.5\n", "unknown key 'extractor.two_shot_paper.chain_drop'"},
        {kTwoLeds + "[extractor.two_shot]\nshrink = \"big\"\n", "extractor.two_shot.shrink: expected a number"},
        {kTwoLeds + "[extractor.two_shot]\nline_pooling = 1\n", "extractor.two_shot.line_pooling: expected true or false"},
        {kTwoLeds + "[extractor.two_shot]\nring_chroma = 0.01\n", "extractor.two_shot.ring_chroma"},
        {kTwoLeds + "[extractor.two_shot_paper]\nline_pooling = true\n", "unknown key 'extractor.two_shot_paper.line_pooling'"},
        {kTwoLeds + "[extractor.two_shot_paper]\nlow = 0.5\nhigh = 0.1\n", "extractor.two_shot_paper: low (0.5) must not exceed"},
        {kTwoLeds + "[noise]\nsigma = [1]\n", "noise.level: missing"},
        {kTwoLeds + "[noise]\nlevel = [16]\n", "noise.sigma: missing"},
        {kTwoLeds + "[noise]\nlevel = []\nsigma = []\n", "noise.level: noise curve has no levels"},
        {kTwoLeds + "[noise]\nlevel = [16, 32]\nsigma = [1.5, -0.5]\n", "noise.sigma: noise curve: sigma -0.5"},
        {kTwoLeds + "[noise]\nlevel = [16, 32]\nsigma_r = [1, 1]\nsigma_g = [1, 0]\nsigma_b = [1, 1]\n",
         "noise.sigma_g: noise curve: sigma 0"},
        {kTwoLeds + "[noise]\nlevel = [32, 16]\nsigma = [1.5, 1.4]\n", "noise.level: noise curve: levels must strictly increase"},
        {kTwoLeds + "[noise]\nlevel = [-1, 16]\nsigma = [1.5, 1.4]\n", "noise.level: noise curve: level -1"},
        {kTwoLeds + "[noise]\nlevel = [16, 32, 64]\nsigma = [1.5, 1.4]\n", "noise.sigma: noise curve: 3 levels but 2 sigmas"},
        {kTwoLeds + "[noise]\nlevel = [16, 32]\nsigma_r = [1, 1]\nsigma_g = [1, 1]\nsigma_b = [1]\n",
         "noise.sigma_b: noise curve: 2 levels but 1"},
        {kTwoLeds + "[noise]\nlevel = [16, 32]\nsigma_r = [1, 1]\nsigma_b = [1, 1]\n", "noise.sigma_g: missing"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\nsigma_g = [1]\n", "noise.sigma: give either sigma"},
        {kTwoLeds + "[noise]\nlevel = [16, nan]\nsigma = [1, 1]\n", "noise.level[1]: must be a finite number"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [inf]\n", "noise.sigma[0]: must be a finite number"},
        {kTwoLeds + "[noise]\nlevel = 16\nsigma = [1]\n", "noise.level: expected an array of numbers"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\nanalog_gain = 0\n", "noise.analog_gain: 0 is out of range"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\ngain = 2\n", "unknown key 'noise.gain'"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\nsharp_ratio = [0.5, 0.5]\n", "noise.sharp_ratio: expected 3 numbers"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\nline_ratio = [0.5, 0.0, 0.5]\n",
         "noise.line_ratio: noise curve: the line_ratio must be 3 numbers (R, G, B) in [0.05, 4]"},
        {kTwoLeds + "[noise]\nlevel = [16]\nsigma = [1]\ndiagonal_ratio = [0.5, 0.5, 9]\n", "noise.diagonal_ratio: noise curve"},
        {"noise = 1\n" + kTwoLeds, "noise: expected a table"},
        {kTwoLeds + "[extractor]\nthin = 1\n", "extractor.thin: expected true or false"},
        {kTwoLeds + "[extractor.two_shot_paper]\ndark_floor = 0\n", "dark_floor: 0 is out of range"},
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
