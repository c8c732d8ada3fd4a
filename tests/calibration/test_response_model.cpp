// SPDX-License-Identifier: MIT
// Response fit and bounded duty solve against exact, hand-built LED models.
#include "response_model.hpp"

#include "rfcam/pipeline/rig.hpp"
#include "rfcam/rig/patterns.hpp"

#include <doctest/doctest.h>

#include <cmath>

using namespace rfcam;
using namespace rfcam::calib;

namespace {

LedModel skewed_led() {
    LedModel m;
    m.a = {{{0.50, 0.06, 0.02}, {0.04, 0.62, 0.05}, {0.03, 0.07, 0.41}}};
    m.dead_zone = {0.04, 0.02, 0.06};
    return m;
}

std::vector<Sample> sweep(const LedModel& m, const std::vector<double>& levels) {
    std::vector<Sample> s;
    for (int k = 0; k < 3; ++k)
        for (double d : levels) {
            Vec3d duty{};
            duty[static_cast<std::size_t>(k)] = d;
            s.push_back({k, d, m.predict(duty)});
        }
    return s;
}

} // namespace

TEST_CASE("fit_led recovers a linear response with dead zones and cross-talk exactly") {
    const LedModel truth = skewed_led();
    LedModel fit;
    REQUIRE(fit_led(sweep(truth, {0.2, 0.4, 0.6, 0.8, 1.0}), fit).empty());
    for (std::size_t c = 0; c < 3; ++c) {
        CHECK(fit.dead_zone[c] == doctest::Approx(truth.dead_zone[c]).epsilon(1e-9));
        for (std::size_t k = 0; k < 3; ++k) CHECK(fit.a[c][k] == doctest::Approx(truth.a[c][k]).epsilon(1e-9));
    }
    CHECK(fit.residual < 1e-9);
    // b = -A t: the affine form with every sub-LED on.
    const Vec3d b = fit.offset();
    const Vec3d d{0.5, 0.7, 0.9};
    const Vec3d p = fit.predict(d);
    for (std::size_t c = 0; c < 3; ++c)
        CHECK(p[c] == doctest::Approx(fit.a[c][0] * d[0] + fit.a[c][1] * d[1] + fit.a[c][2] * d[2] + b[c]));
}

TEST_CASE("fit_led reports a non-linear response as a large residual and a dead channel as an error") {
    std::vector<Sample> s = sweep(skewed_led(), {0.2, 0.4, 0.6, 0.8, 1.0});
    for (Sample& x : s) x.rgb[static_cast<std::size_t>(x.channel)] *= 1.0 + 0.8 * (x.duty - 0.6) * (x.duty - 0.6) * 4.0;
    LedModel fit;
    REQUIRE(fit_led(s, fit).empty());
    CHECK(fit.residual > 0.02);
    for (Sample& x : s)
        if (x.channel == 2) x.rgb = {0.0, 0.0, 0.0};
    CHECK(fit_led(s, fit).find("sub-LED B") != std::string::npos);
}

TEST_CASE("box_least_squares is the exact optimum over the box") {
    const std::vector<Vec3d> rows{{1.0, 0.2, 0.0}, {0.1, 1.0, 0.3}, {0.0, 0.4, 1.0}, {0.5, 0.5, 0.5}};
    const std::vector<double> rhs{1.4, -0.3, 0.8, 0.2};
    const Vec3d lo{0.0, 0.0, 0.0}, hi{1.0, 1.0, 0.5};
    const Vec3d x = box_least_squares(rows, rhs, lo, hi);
    auto cost = [&](const Vec3d& v) {
        double c = 0.0;
        for (std::size_t r = 0; r < rows.size(); ++r) {
            const double e = rows[r][0] * v[0] + rows[r][1] * v[1] + rows[r][2] * v[2] - rhs[r];
            c += e * e;
        }
        return c;
    };
    for (std::size_t k = 0; k < 3; ++k) CHECK((x[k] >= lo[k] && x[k] <= hi[k]));
    const double best = cost(x);
    for (int i = 0; i <= 20; ++i)
        for (int j = 0; j <= 20; ++j)
            for (int k = 0; k <= 20; ++k) CHECK_FALSE(cost({i / 20.0, j / 20.0, k * 0.5 / 20.0}) < best - 1e-12);
}

TEST_CASE("solve_duty: exact hue at the asked value on every hue of the 8-ring, within the ceiling") {
    const LedModel m = skewed_led();
    for (int i = 0; i < 16; ++i) {
        const double hue = 22.5 * i;
        const Vec3d d = solve_duty(m, hue, 0.3, 0.9);
        for (double v : d) CHECK((v >= 0.0 && v <= 0.9));
        const HueSat hs = hue_sat(m.predict(d));
        CHECK(angle_distance_deg(hs.hue_deg, hue) < 0.05);
        CHECK(hs.value == doctest::Approx(0.3).epsilon(1e-3));
        CHECK(hs.saturation > 0.8);
    }
    // An ideal LED: the ideal HSV color itself.
    LedModel ideal;
    ideal.a = {{{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}};
    const Vec3d d = solve_duty(ideal, 45.0, 0.8, 1.0);
    const auto want = sim::hue_rgb(45.0);
    for (std::size_t k = 0; k < 3; ++k) CHECK(d[k] == doctest::Approx(0.8 * want[k]).epsilon(1e-6));
}
