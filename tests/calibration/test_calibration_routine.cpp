// SPDX-License-Identifier: MIT
// The whole calibration routine on the virtual rig: what it recovers, the two-shot F1, refusals.
#include "calibration.hpp"
#include "edge_score.hpp"
#include "virtual_calibration_rig.hpp"

#include "rfcam/pipeline/extractor.hpp"
#include "rfcam/pipeline/fast.hpp"
#include "rfcam/rig/capture.hpp"
#include "rfcam/rig/patterns.hpp"

#include <algorithm>
#include <array>
#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <random>

using namespace rfcam;
using namespace rfcam::calib;

namespace {

constexpr double kSpread = 0.25; // gains 1 +- 25%, cross-talk up to 12.5%, dead zones up to 6%

sim::RingModel spread_ring(std::uint64_t seed) {
    sim::RingModel ring = sim::RingModel::regular(8);
    ring.randomize_response(kSpread, seed);
    return ring;
}

std::string run(CalibrationRig& rig, CalibrationResult& res, CalibrationOptions opt = {},
                std::vector<std::string>* lines = nullptr) {
    return run_calibration(rig, opt, [&](const std::string& l) { if (lines) lines->push_back(l); }, res);
}

/// A rig whose frames flicker in brightness (+-25%, random per frame): no linear fit survives it.
class FlickerRig final : public CalibrationRig {
public:
    explicit FlickerRig(VirtualCalibrationRig& inner) : inner_(inner) {}
    Rig rig() const override { return inner_.rig(); }
    double nominal_exposure_ms() const override { return inner_.nominal_exposure_ms(); }
    std::string describe() const override { return "flickering " + inner_.describe(); }
    std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) override {
        std::uniform_real_distribution<double> u(0.75, 1.25);
        return inner_.capture(duty, exposure_ms * u(rng_), out);
    }

private:
    VirtualCalibrationRig& inner_;
    std::mt19937 rng_{42};
};

/// Two-shot F1 of M1/M2 rendered with `duty_m1`/`duty_m2` on the capture's scene and ring.
double two_shot_f1(const sim::SimConfig& cfg, const sim::CaptureSet& cap, const std::vector<float>& m1,
                   const std::vector<float>& m2) {
    sim::VirtualRig rig;
    REQUIRE(rig.setup(cap.scene, cap.ring, cfg.light, cfg.sensor).empty());
    ColorImage f1, f2;
    sim::FrameRequest r;
    r.duty = m1;
    r.noise_seed = sim::image_noise_seed(cfg.scene.seed, 1);
    REQUIRE(rig.render(r, f1).empty());
    r.duty = m2;
    r.noise_seed = sim::image_noise_seed(cfg.scene.seed, 2);
    REQUIRE(rig.render(r, f2).empty());
    Frames frames;
    frames.m1 = f1.view();
    frames.m2 = f2.view();
    std::string err;
    ExtractorParams params;
    params.two_shot.noise = NoiseModel::fit(rig.noise_curve()); // the sensor's true noise at this setup
    // The fast path: the reference's edges bit for bit (tests/pipeline), in a fraction of the time.
    auto ex = make_fast_extractor(Method::TwoShot, cap.ring.rig, params, FastOptions{}, err);
    REQUIRE_MESSAGE(ex, err);
    EdgeMap e;
    REQUIRE(ex->extract(frames, e).empty());
    return score_edges(e.labels.view(), cap.truth.edges.view(), cap.truth.labels.view(), cap.ring.rig.size(), 2.0).f1;
}

} // namespace

TEST_CASE("calibration on an ideal ring keeps the ideal colors") {
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8)).empty());
    CalibrationResult res;
    REQUIRE(run(rig, res) == "");
    for (const LedReport& l : res.leds) {
        CHECK(l.naive_hue_error_deg < 1.5);
        CHECK(l.hue_error_deg < 1.5);
        CHECK(l.saturation > 0.95);
    }
    for (const LedCalibration& l : res.data.leds)
        for (std::size_t c = 0; c < 3; ++c) CHECK(l.model.dead_zone[c] < 0.01);
}

TEST_CASE("calibration with +-25% gain spread and cross-talk: every LED within 3 degrees, measured") {
    for (std::uint64_t seed : {1u, 7u}) {
        CAPTURE(seed);
        const sim::RingModel ring = spread_ring(seed);
        VirtualCalibrationRig rig;
        REQUIRE(rig.setup(ring).empty());
        CalibrationResult res;
        std::vector<std::string> lines;
        REQUIRE(run(rig, res, {}, &lines) == "");
        CHECK(lines.size() >= 8 + 8 + 4);
        std::string before = "hue error before (H/H-bar):", after = "hue error after:";
        for (std::size_t i = 0; i < res.leds.size(); ++i) {
            const LedReport& l = res.leds[i];
            char b[96];
            std::snprintf(b, sizeof b, " %zu:%.1f/%.1f", i, l.naive_hue_error_deg, l.naive_hbar_hue_error_deg);
            before += b;
            std::snprintf(b, sizeof b, " %zu:%.2f", i, l.hue_error_deg);
            after += b;
            CHECK(l.hue_error_deg <= 3.0);
            CHECK(l.value_error == doctest::Approx(0.0).epsilon(0.03));
        }
        MESSAGE("seed " << seed << ": " << before);
        MESSAGE("seed " << seed << ": " << after << " (worst before " << res.worst_naive_hue_error_deg << ")");
        CHECK(res.worst_naive_hue_error_deg > 5.0); // the spread matters ...
        CHECK(res.worst_hue_error_deg <= 3.0);       // ... and calibration undoes it
        // The fit sees the truth: A = crosstalk * diag(gain) * k, dead zones = offsets.
        const double k = res.data.leds[0].model.a[0][0] / (ring.response[0].crosstalk[0][0] * ring.response[0].gain[0]);
        for (std::size_t i = 0; i < 8; ++i)
            for (std::size_t c = 0; c < 3; ++c) {
                CHECK(res.data.leds[i].model.dead_zone[c] == doctest::Approx(ring.response[i].offset[c]).epsilon(0.02).scale(1.0));
                for (std::size_t s = 0; s < 3; ++s)
                    CHECK(res.data.leds[i].model.a[c][s] ==
                          doctest::Approx(k * ring.response[i].crosstalk[c][s] * ring.response[i].gain[s]).epsilon(0.03).scale(0.3 * k));
            }
    }
}

TEST_CASE("two-shot F1 after calibration is within 0.02 of the ideal ring's (mean of 6 scenes)") {
    // One scene's F1 moves by +-0.04 with any small change of the light, so
    // the figure is the mean over six scenes. At the suite's 640x480: at
    // 320x240 most shadows are 1-2 px wide, and there the cross-talk of a
    // spread ring (up to 12.5%, which no calibration can take back: it
    // would need negative duty cycles) costs the saturation a thin shadow
    // needs to stand out of the sensor's noise (measured: shapes 0.877 ideal,
    // 0.786 uncalibrated, 0.766 calibrated at 320x240; 0.984, 0.983, 0.982 at 640x480).
    // render_capture_set draws the LED responses from the scene seed: every
    // scene has the same ring, calibrated once.
    double sum_ideal = 0.0, sum_uncal = 0.0, sum_cal = 0.0;
    int count = 0;
    CalibrationData cal;
    std::string per_scene;
    for (const char* name : {"shapes", "bin", "print", "boxes", "cylinders", "spheres"}) {
        sim::SimConfig cfg = sim::default_config(name, 1);
        sim::CaptureOptions only_pair;
        only_pair.flashes = only_pair.white = only_pair.ambient = false;
        sim::CaptureSet ideal;
        REQUIRE(sim::render_capture_set(cfg, ideal, only_pair).empty());
        const double f_ideal = two_shot_f1(cfg, ideal, sim::duty_m1(ideal.ring.rig), sim::duty_m2(ideal.ring.rig));
        cfg.led_spread = kSpread;
        sim::CaptureSet spread;
        REQUIRE(sim::render_capture_set(cfg, spread, only_pair).empty());
        REQUIRE_FALSE(spread.ring.response.empty());
        const double f_uncal = two_shot_f1(cfg, spread, sim::duty_m1(spread.ring.rig), sim::duty_m2(spread.ring.rig));
        if (cal.leds.empty()) {
            VirtualCalibrationRig rig;
            REQUIRE(rig.setup(spread.ring).empty());
            CalibrationResult res;
            REQUIRE(run(rig, res) == "");
            cal = res.data;
        }
        const double f_cal = two_shot_f1(cfg, spread, pattern_duties(cal, 0), pattern_duties(cal, 1));
        char b[128];
        std::snprintf(b, sizeof b, " %s %.3f/%.3f/%.3f", name, f_ideal, f_uncal, f_cal);
        per_scene += b;
        sum_ideal += f_ideal, sum_uncal += f_uncal, sum_cal += f_cal;
        ++count;
    }
    const double f_ideal = sum_ideal / count, f_uncal = sum_uncal / count, f_cal = sum_cal / count;
    MESSAGE("two-shot F1 (ideal/uncalibrated/calibrated), 640x480:" << per_scene);
    MESSAGE("two-shot F1 mean: ideal " << f_ideal << ", uncalibrated " << f_uncal << ", calibrated " << f_cal);
    CHECK(std::abs(f_cal - f_ideal) <= 0.02);
}

TEST_CASE("calibration refuses a dark target, a saturated target and a poor fit, with the reason") {
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(spread_ring(3)).empty());
    CalibrationResult res;
    CalibrationOptions dark;
    dark.exposure_ms = 0.02 * rig.nominal_exposure_ms();
    const std::string e_dark = run(rig, res, dark);
    MESSAGE(e_dark);
    CHECK(e_dark.rfind("target too dark:", 0) == 0);

    CalibrationOptions hot;
    hot.exposure_ms = 12.0 * rig.nominal_exposure_ms();
    const std::string e_hot = run(rig, res, hot);
    MESSAGE(e_hot);
    CHECK(e_hot.rfind("target saturated:", 0) == 0);

    FlickerRig flicker(rig);
    const std::string e_fit = run(flicker, res);
    MESSAGE(e_fit);
    CHECK(e_fit.rfind("fit poor:", 0) == 0);

    std::atomic<bool> cancel{true};
    CHECK(run_calibration(rig, {}, nullptr, res, &cancel) == "cancelled");
}

TEST_CASE("calibrate options parse and refuse bad words") {
    CalibrationOptions o;
    REQUIRE(parse_calibration_options({"roi=10,20,30,40", "levels=4", "max-duty=0.9", "mode=shared", "naive=off"}, o).empty());
    CHECK(o.roi == std::array<int, 4>{10, 20, 30, 40});
    CHECK(o.levels == 4);
    CHECK(o.max_duty == doctest::Approx(0.9));
    CHECK_FALSE(o.per_led);
    CHECK_FALSE(o.measure_naive);
    CHECK(parse_calibration_options({"levels=1"}, o).find("levels") != std::string::npos);
    CHECK(parse_calibration_options({"roi=1,2,3"}, o).find("roi") != std::string::npos);
    CHECK(parse_calibration_options({"bogus=1"}, o).find("unknown option 'bogus'") != std::string::npos);
    CHECK(parse_calibration_options({"levels"}, o).find("key=value") != std::string::npos);
    CHECK(parse_calibration_options({"min-duty=0.9", "max-duty=0.5"}, o).find("below") != std::string::npos);
}
