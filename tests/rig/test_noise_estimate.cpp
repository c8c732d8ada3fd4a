// SPDX-License-Identifier: MIT
// The noise curve estimated from a rendered flash pair against the virtual sensor's truth.
#include "rfcam/pipeline/noise.hpp"
#include "rfcam/rig/capture.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <string>

using namespace rfcam;

namespace {

/// M1 and M2 of `scene` (640x480) at `low_light`, with or without a demosaic.
sim::CaptureSet render_pair(const char* scene, double low_light, bool demosaic) {
    sim::SimConfig cfg = sim::default_config(scene, 1);
    cfg.low_light_gain = low_light;
    cfg.sensor.demosaic = demosaic;
    sim::CaptureOptions only_pair;
    only_pair.flashes = only_pair.white = only_pair.ambient = false;
    sim::CaptureSet cap;
    REQUIRE(sim::render_capture_set(cfg, cap, only_pair).empty());
    return cap;
}

/// Renders M1 and M2 of `scene` (640x480) at `low_light` and returns the
/// worst relative error of the estimate's fitted sigma against the sensor's
/// true sigma (CaptureSet::noise) over levels lo..hi.
double worst_error(const char* scene, double low_light, float lo, float hi, double tolerance, bool demosaic = false) {
    const sim::CaptureSet cap = render_pair(scene, low_light, demosaic);
    std::string why;
    const NoiseCurve est = estimate_noise_curve(cap.m1.view(), cap.m2.view(), why);
    REQUIRE_MESSAGE(!est.empty(), why);
    REQUIRE(est.validate().empty());
    const NoiseModel fit = NoiseModel::fit(est);
    double worst = 0.0;
    for (float v = lo; v <= hi; v += 8.0f)
        for (int c = 0; c < 3; ++c) {
            const double rel = std::sqrt(fit.variance(c, v)) / cap.noise.sigma_at(c, v) - 1.0;
            CAPTURE(scene);
            CAPTURE(v);
            CAPTURE(c);
            CHECK(std::abs(rel) <= tolerance);
            worst = std::max(worst, std::abs(rel));
        }
    return worst;
}

} // namespace

TEST_CASE("noise estimate: the fitted curve against the true sigma, with and without a demosaic") {
    // Textured planes: close everywhere.
    SUBCASE("checker at gain 1") { MESSAGE("worst " << worst_error("checker", 1.0, 56.0f, 224.0f, 0.15)); }
    SUBCASE("checker, demosaiced") { MESSAGE("worst " << worst_error("checker", 1.0, 56.0f, 224.0f, 0.15, true)); }
    // The bin at gain 8: the floor and walls (levels up to 150) close; above them, the curved metal parts,
    // whose M1 / M2 ratio turns within a few pixels, read high (the estimate errs toward fewer edges).
    SUBCASE("the bin at gain 8") { MESSAGE("worst " << worst_error("bin", 8.0, 56.0f, 150.0f, 0.40)); }
    SUBCASE("the bin at gain 8, demosaiced") { MESSAGE("worst " << worst_error("bin", 8.0, 56.0f, 150.0f, 0.40, true)); }
    // A printed poster behind objects at gain 8.
    SUBCASE("print at gain 8") { MESSAGE("worst " << worst_error("print", 8.0, 56.0f, 200.0f, 0.12)); }
    SUBCASE("print at gain 8, demosaiced") { MESSAGE("worst " << worst_error("print", 8.0, 56.0f, 200.0f, 0.35, true)); }
}

namespace {

/// The PoolingRatios estimated from a rendered pair and the sensor's truth (CaptureSet::noise).
void check_ratios(const char* scene, bool demosaic, double tolerance) {
    const sim::CaptureSet cap = render_pair(scene, 1.0, demosaic);
    std::string why;
    const NoiseCurve est = estimate_noise_curve(cap.m1.view(), cap.m2.view(), why);
    REQUIRE_MESSAGE(!est.empty(), why);
    const PoolingRatios& want = cap.noise.pooling;
    CHECK(want.independent() == !demosaic);
    const std::array<float, 3>* const got[3] = {&est.pooling.sharp, &est.pooling.line, &est.pooling.diagonal};
    const std::array<float, 3>* const truth[3] = {&want.sharp, &want.line, &want.diagonal};
    for (int k = 0; k < 3; ++k)
        for (std::size_t c = 0; c < 3; ++c) {
            CAPTURE(scene);
            CAPTURE(PoolingRatios::kKeys[k]);
            CAPTURE(c);
            CHECK((*got[k])[c] == doctest::Approx((*truth[k])[c]).epsilon(tolerance));
        }
}

} // namespace

TEST_CASE("noise estimate: the pooling ratios against the sensor's, with and without a demosaic") {
    // The bilinear demosaic's ratios (the sharp pooling 0.435 for R and B, 0.579 for G; the lines 0.43-0.69).
    const PoolingRatios d = sim::SensorModel::demosaic_pooling_ratios();
    CHECK(d.sharp[0] == doctest::Approx(0.435).epsilon(0.01));
    CHECK(d.sharp[1] == doctest::Approx(0.579).epsilon(0.01));
    CHECK(d.line[1] == doctest::Approx(0.688).epsilon(0.01));
    CHECK(d.diagonal[2] == doctest::Approx(0.426).epsilon(0.01));
    SUBCASE("bin, demosaiced") { check_ratios("bin", true, 0.05); }
    SUBCASE("checker, demosaiced") { check_ratios("checker", true, 0.05); }
    // White pixel noise: 1 within the estimate's bias (what texture the ratio alpha leaves, about 4%).
    SUBCASE("bin") { check_ratios("bin", false, 0.08); }
    SUBCASE("checker") { check_ratios("checker", false, 0.08); }
}
