// SPDX-License-Identifier: MIT
// The calibration's noise measurement (EMVA 1288 temporal noise) against the virtual sensor's truth.
#include "calibration.hpp"
#include "calibration_file.hpp"
#include "virtual_calibration_rig.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdio>
#include <string>

using namespace rfcam;
using namespace rfcam::calib;

namespace {

/// The LED sweeps are not what this file tests: the shortest routine that
/// still measures the noise (shared response, no uncalibrated pass, 3 duty steps).
CalibrationOptions quick() {
    CalibrationOptions o;
    o.per_led = false;
    o.measure_naive = false;
    o.levels = 3;
    return o;
}

/// Runs the calibration and checks every level and channel of the measured
/// curve against SensorModel::noise_sigma at the rig's gain and that level's
/// exposure; returns the table (level, measured R G B, true, worst relative error).
std::string check_against_truth(VirtualCalibrationRig& rig, std::size_t min_levels, float check_from_level = 0.0f) {
    CalibrationResult res;
    REQUIRE(run_calibration(rig, quick(), nullptr, res) == "");
    const NoiseCurve& n = res.data.noise;
    REQUIRE(n.validate() == "");
    REQUIRE(res.noise_exposure_ms.size() == n.level.size());
    CHECK(n.level.size() >= min_levels);
    CHECK(n.level.front() >= 12.0f); // the 8-bit output is not clipped at 0 there
    CHECK(n.level.back() <= 240.0f);
    const sim::SensorModel& sensor = rig.virtual_rig().sensor();
    const double gain = rig.virtual_rig().analog_gain();
    CHECK(n.analog_gain == doctest::Approx(gain));
    char line[160];
    std::snprintf(line, sizeof line, "gain %.2f, exposure %.3f ms nominal\n  level  measured R/G/B        true   rel. error\n",
                  gain, rig.nominal_exposure_ms());
    std::string table = line;
    for (std::size_t i = 0; i < n.level.size(); ++i) {
        const double truth = sensor.noise_sigma(n.level[i], gain, res.noise_exposure_ms[i]);
        double worst = 0.0;
        for (int c = 0; c < 3; ++c) {
            const double m = n.sigma[static_cast<std::size_t>(c)][i];
            // The truth at the extractor's pooling scale (the channel's: a demosaic makes them differ).
            const double truth_c = sensor.noise_sigma(n.level[i], gain, res.noise_exposure_ms[i], c);
            const double rel = m / truth_c - 1.0;
            if (std::abs(rel) > std::abs(worst)) worst = rel;
            CAPTURE(i);
            CAPTURE(c);
            CAPTURE(n.level[i]);
            if (n.level[i] >= check_from_level) CHECK(std::abs(rel) <= 0.10);
        }
        std::snprintf(line, sizeof line, "  %5.1f  %.3f %.3f %.3f  %.3f  %+.1f%%\n", static_cast<double>(n.level[i]),
                      static_cast<double>(n.sigma[0][i]), static_cast<double>(n.sigma[1][i]),
                      static_cast<double>(n.sigma[2][i]), truth, 100.0 * worst);
        table += line;
    }
    return table;
}

/// A camera whose trigger refuses exposures shorter than its flash delay (the MCU's SET_TIMING).
class MinExposureRig final : public CalibrationRig {
public:
    MinExposureRig(VirtualCalibrationRig& inner, double min_ms) : inner_(inner), min_ms_(min_ms) {}
    Rig rig() const override { return inner_.rig(); }
    double nominal_exposure_ms() const override { return inner_.nominal_exposure_ms(); }
    std::string describe() const override { return inner_.describe(); }
    CameraTone tone_curve() const override { return inner_.tone_curve(); }
    double analog_gain() const override { return inner_.analog_gain(); }
    std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) override {
        if (exposure_ms < min_ms_) {
            ++refused;
            return "SET_TIMING refused exposure " + std::to_string(exposure_ms) + " ms";
        }
        return inner_.capture(duty, exposure_ms, out);
    }
    int refused = 0;

private:
    VirtualCalibrationRig& inner_;
    double min_ms_;
};

} // namespace

TEST_CASE("noise curve: measured on the white target within 10% of the default sensor's truth (gain 1)") {
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8)).empty());
    REQUIRE(rig.virtual_rig().analog_gain() == doctest::Approx(1.0));
    MESSAGE("default sensor (auto exposure): " << check_against_truth(rig, 8));
    // Independent pixels: the pooling ratios 1 (within the measurement's spread).
    CalibrationResult res;
    REQUIRE(run_calibration(rig, quick(), nullptr, res) == "");
    for (const std::array<float, 3>* r : {&res.data.noise.pooling.sharp, &res.data.noise.pooling.line, &res.data.noise.pooling.diagonal})
        for (float v : *r) CHECK(v == doctest::Approx(1.0).epsilon(0.05));
}

TEST_CASE("noise curve: a demosaicing sensor, measured at the extractor's pooling scale within 10% from code 20") {
    sim::SensorModel sensor;
    sensor.demosaic = true;
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8), {}, {}, sensor).empty());
    // At code 16 the pooled difference of the card's 160x120 pixels reads 17% high (clipping at 0 is near).
    MESSAGE("bilinear RGGB demosaic: " << check_against_truth(rig, 8, 20.0f));
    // The pooling ratios, measured between frames of the white target, against the demosaic's.
    CalibrationResult res;
    REQUIRE(run_calibration(rig, quick(), nullptr, res) == "");
    const PoolingRatios want = sim::SensorModel::demosaic_pooling_ratios();
    for (std::size_t c = 0; c < 3; ++c) {
        CAPTURE(c);
        CHECK(res.data.noise.pooling.sharp[c] == doctest::Approx(want.sharp[c]).epsilon(0.05));
        CHECK(res.data.noise.pooling.line[c] == doctest::Approx(want.line[c]).epsilon(0.05));
        CHECK(res.data.noise.pooling.diagonal[c] == doctest::Approx(want.diagonal[c]).epsilon(0.05));
    }
    // The pooled truth is above even a photosite's own sigma (the interpolated pixels share its noise).
    CHECK(sensor.noise_sigma(128.0, 1.0, 10.0, 0) > 1.3 * sensor.noise_sigma(128.0, 1.0, 10.0));
    CHECK(sensor.noise_sigma(128.0, 1.0, 10.0, 1) > 1.1 * sensor.noise_sigma(128.0, 1.0, 10.0));
}

TEST_CASE("noise curve: within 10% at analog gain 4 (auto exposure off)") {
    // The same light per frame as auto exposure gives at gain 1: a quarter of its exposure.
    VirtualCalibrationRig probe;
    REQUIRE(probe.setup(sim::RingModel::regular(8)).empty());
    sim::SensorModel sensor;
    sensor.auto_exposure = false;
    sensor.analog_gain = 4.0;
    sensor.exposure_ms = probe.nominal_exposure_ms() / 4.0;
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8), {}, {}, sensor).empty());
    REQUIRE(rig.virtual_rig().analog_gain() == doctest::Approx(4.0));
    MESSAGE("auto exposure off: " << check_against_truth(rig, 6));
}

TEST_CASE("noise curve: exposures the camera refuses are lengthened, the LEDs dimmed to keep the level") {
    VirtualCalibrationRig inner;
    REQUIRE(inner.setup(sim::RingModel::regular(8)).empty());
    MinExposureRig rig(inner, 0.3); // the appliance's 300 us flash delay
    CalibrationResult res;
    std::vector<std::string> lines;
    REQUIRE(run_calibration(rig, quick(), [&](const std::string& l) { lines.push_back(l); }, res) == "");
    CHECK(rig.refused > 0);
    const NoiseCurve& n = res.data.noise;
    REQUIRE(n.validate() == "");
    CHECK(n.level.size() == 10); // every level, the low ones at 0.3 ms and more
    CHECK(n.level.front() == doctest::Approx(16.0).epsilon(0.1));
    for (double e : res.noise_exposure_ms) CHECK(e >= 0.3);
    const sim::SensorModel& sensor = inner.virtual_rig().sensor();
    for (std::size_t i = 0; i < n.level.size(); ++i)
        for (std::size_t c = 0; c < 3; ++c) {
            CAPTURE(n.level[i]);
            CHECK(n.sigma[c][i] == doctest::Approx(sensor.noise_sigma(n.level[i], 1.0, res.noise_exposure_ms[i])).epsilon(0.10));
        }
    CHECK(lines.back().find("exposures lengthened after a refusal") == std::string::npos); // that is the "noise:" line's
    bool noted = false;
    for (const std::string& l : lines) noted |= l.rfind("noise: 10 levels", 0) == 0 && l.find("exposures lengthened") != std::string::npos;
    CHECK(noted);
}

TEST_CASE("noise curve: a spread ring (unequal white) still gives one level per pair, sorted") {
    sim::RingModel ring = sim::RingModel::regular(8);
    ring.randomize_response(0.25, 5);
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(ring).empty());
    CalibrationOptions per_led = quick();
    per_led.per_led = true; // the shared response cannot light a spread ring at its hues
    CalibrationResult res;
    REQUIRE(run_calibration(rig, per_led, nullptr, res) == "");
    REQUIRE(res.data.noise.validate() == "");
    const sim::SensorModel& sensor = rig.virtual_rig().sensor();
    for (std::size_t i = 0; i < res.data.noise.level.size(); ++i)
        for (std::size_t c = 0; c < 3; ++c)
            CHECK(res.data.noise.sigma[c][i] ==
                  doctest::Approx(sensor.noise_sigma(res.data.noise.level[i], 1.0, res.noise_exposure_ms[i])).epsilon(0.12));
}

TEST_CASE("noise curve: noise=off measures none - pairs merge, sort and interpolate per channel") {
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8)).empty());
    CalibrationOptions off = quick();
    REQUIRE(parse_calibration_options({"noise=off"}, off).empty());
    CalibrationResult res;
    REQUIRE(run_calibration(rig, off, nullptr, res) == "");
    CHECK(res.data.noise.empty());
    CHECK(res.noise_samples.empty());

    // Two samples 0.4 codes apart merge; the channels' own means are interpolated.
    std::vector<NoiseSample> s = {
        {2.0, {100.0, 102.0, 98.0}, {1.3, 1.4, 1.2}},
        {1.0, {50.0, 52.0, 48.0}, {1.5, 1.6, 1.4}},
        {1.1, {50.4, 52.4, 48.4}, {1.5, 1.6, 1.4}},
    };
    std::vector<double> exposure;
    const NoiseCurve c = noise_curve_of(s, 2.0, 1.0, &exposure);
    REQUIRE(c.validate() == "");
    REQUIRE(c.level.size() == 2);
    CHECK(c.level[0] == doctest::Approx(50.2));
    CHECK(c.level[1] == doctest::Approx(100.0));
    CHECK(exposure[0] == doctest::Approx(1.05));
    CHECK(c.analog_gain == doctest::Approx(2.0));
    CHECK(c.sigma[0][1] == doctest::Approx(1.3));
    CHECK(c.sigma[1][1] == doctest::Approx(1.4 + (100.0 - 102.0) * (1.4 - 1.6) / (102.0 - 52.2)).epsilon(1e-4));
    CHECK(noise_curve_of({}, 1.0).empty());
}

TEST_CASE("pair_noise: the difference of two frames removes a fixed pattern") {
    ColorImage a(40, 30), b(40, 30);
    std::uint32_t h = 12345;
    auto rnd = [&h] { return (h = h * 1664525u + 1013904223u) >> 24; };
    for (std::size_t i = 0; i < a.pixels.size(); ++i) {
        const int fixed = static_cast<int>(i % 7) * 10; // a strong fixed pattern, the same in both
        a.pixels[i] = static_cast<std::uint8_t>(60 + fixed + (rnd() & 1));
        b.pixels[i] = static_cast<std::uint8_t>(60 + fixed + (rnd() & 1));
    }
    const PairNoise p = pair_noise(a, b, {0, 0, 40, 30});
    for (std::size_t c = 0; c < 3; ++c) CHECK(p.sigma[c] == doctest::Approx(0.5).epsilon(0.05)); // a fair coin: sigma 1/2
    CHECK(p.clipped == 0.0);
}

TEST_CASE("tone curves: the rig's, the option's, and their names") {
    VirtualCalibrationRig rig;
    REQUIRE(rig.setup(sim::RingModel::regular(8)).empty());
    CHECK(rig.tone_curve().name() == "srgb");
    CHECK(rig.tone_curve().decode(255.0) == doctest::Approx(1.0));
    CHECK(rig.tone_curve().decode(128.0) == doctest::Approx(0.2158605).epsilon(1e-5));
    CameraTone t;
    CHECK(CameraTone::parse("gamma:1.8", t));
    CHECK(t.name() == "gamma:1.80");
    CHECK(t.decode(127.5) == doctest::Approx(std::pow(0.5, 1.8)));
    CHECK(CameraTone::parse("linear", t));
    CHECK(t.decode(51.0) == doctest::Approx(0.2));
    CHECK_FALSE(CameraTone::parse("gamma:99", t));
    CHECK_FALSE(CameraTone::parse("log", t));
    CalibrationOptions o;
    REQUIRE(parse_calibration_options({"tone=linear"}, o).empty());
    REQUIRE(o.tone);
    CHECK(o.tone->curve == sim::ToneCurve::Linear);
    REQUIRE(parse_calibration_options({"tone=auto"}, o).empty());
    CHECK_FALSE(o.tone);
    CHECK(parse_calibration_options({"tone=hdr"}, o).find("tone must be") != std::string::npos);
    CHECK(parse_calibration_options({"noise=maybe"}, o).find("noise must be on or off") != std::string::npos);

    // Decoding with the wrong curve (linear on an sRGB camera) bends the response: the fit refuses.
    CalibrationOptions wrong = quick();
    wrong.tone = CameraTone{sim::ToneCurve::Linear};
    CalibrationResult res;
    CHECK(run_calibration(rig, wrong, nullptr, res).rfind("fit poor:", 0) == 0);
}
