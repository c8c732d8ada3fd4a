// SPDX-License-Identifier: MIT
// Line fitting and the directional distance transform against brute force.
#include "rfcam/pose/chamfer.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <doctest/doctest.h>
#include <random>

using namespace rfcam;
using namespace rfcam::pose;

namespace {

int circ(int a, int b, int q) {
    const int d = std::abs(a - b) % q;
    return std::min(d, q - d);
}

} // namespace

TEST_CASE("directional distance transform equals the brute-force minimum over points and orientations") {
    const int w = 61, h = 47;
    for (bool directed : {true, false}) {
        CAPTURE(directed);
        ChamferParams p;
        p.directed = directed;
        p.channels = directed ? 12 : 6;
        p.lambda_px_per_rad = 5.0;
        p.tau_px = 9.0;
        std::mt19937 rng(7);
        std::vector<Segment> segs;
        for (int i = 0; i < 25; ++i) {
            Segment s; // single-pixel segments: their rasterization is the point itself
            s.x0 = s.x1 = static_cast<double>(rng() % w);
            s.y0 = s.y1 = static_cast<double>(rng() % h);
            s.normal_deg = static_cast<double>(rng() % 360);
            s.directed = true;
            segs.push_back(s);
        }
        DirectionalChamfer dt;
        dt.build(segs, w, h, p);
        const int q = dt.channels();
        const double span = directed ? 360.0 : 180.0;
        const double step = p.lambda_px_per_rad * (span / q) * 3.14159265358979323846 / 180.0;
        double worst = 0;
        for (int c = 0; c < q; ++c)
            for (int y = 0; y < h; ++y)
                for (int x = 0; x < w; ++x) {
                    double best = 1e9;
                    for (int c2 = 0; c2 < q; ++c2) {
                        double d = p.tau_px;
                        for (const Segment& s : segs)
                            if (dt.channel_of(s.normal_deg) == c2) d = std::min(d, std::hypot(x - s.x0, y - s.y0));
                        best = std::min(best, d + step * circ(c, c2, q));
                    }
                    worst = std::max(worst, std::abs(best - dt.dt(c, x, y)));
                }
        CHECK(worst < 2e-3);
    }
}

TEST_CASE("the integral-image line cost equals the direct sum along the same digital line") {
    std::mt19937 gen(3);
    auto rng = [&] { return static_cast<int>(gen() % 100000); };
    std::vector<Segment> segs;
    for (int i = 0; i < 40; ++i) {
        Segment s;
        s.x0 = rng() % 200, s.y0 = rng() % 150;
        s.x1 = s.x0 + rng() % 41 - 20, s.y1 = s.y0 + rng() % 41 - 20;
        s.normal_deg = rng() % 360;
        s.directed = rng() % 2 != 0;
        segs.push_back(s);
    }
    DirectionalChamfer dt;
    dt.build(segs, 200, 150, ChamferParams{});
    int checked = 0;
    for (int i = 0; i < 500; ++i) {
        const int c = rng() % dt.channels();
        const double th = (c * 360.0 / dt.channels() + 90.0) * 3.14159265358979323846 / 180.0;
        const double x0 = 20 + rng() % 160, y0 = 20 + rng() % 110, len = rng() % 25;
        const double x1 = x0 + len * std::cos(th), y1 = y0 + len * std::sin(th);
        double a, b;
        int na, nb;
        const bool ia = dt.line_sum(c, x0, y0, x1, y1, a, na), ib = dt.line_sum_direct(c, x0, y0, x1, y1, b, nb);
        REQUIRE(ia == ib);
        if (!ia) continue;
        ++checked;
        CHECK(na == nb);
        CHECK(a == doctest::Approx(b).epsilon(1e-4).scale(1.0));
    }
    CHECK(checked > 400);
    // Off the image: refused.
    double s;
    int n;
    CHECK_FALSE(dt.line_sum(0, -5, 10, 5, 10, s, n));
}

TEST_CASE("line fitting finds a labelled rectangle's four sides with outward normals") {
    const Rig rig = Rig::regular(8);
    Plane<std::uint8_t> lab(120, 90, 0);
    // Sides of the rectangle x 20..99, y 15..69: outward normals left (180), right (0), up (270), down (90).
    for (int x = 20; x <= 99; ++x) lab.at(x, 15) = 1 + 6, lab.at(x, 69) = 1 + 2;
    for (int y = 16; y <= 68; ++y) lab.at(20, y) = 1 + 4, lab.at(99, y) = 1 + 0;
    auto segs = fit_segments(lab.view(), rig);
    std::vector<double> normals;
    for (const auto& s : segs)
        if (s.length() > 40) {
            CHECK(s.directed);
            normals.push_back(s.normal_deg);
        }
    REQUIRE(normals.size() == 4);
    std::sort(normals.begin(), normals.end());
    CHECK(normals[0] == doctest::Approx(0).epsilon(0.02).scale(10));
    CHECK(normals[1] == doctest::Approx(90).epsilon(0.02));
    CHECK(normals[2] == doctest::Approx(180).epsilon(0.02));
    CHECK(normals[3] == doctest::Approx(270).epsilon(0.02));
    // Without LED labels (Canny's 255) the sides are undirected, normals in [0, 180).
    for (int y = 0; y < 90; ++y)
        for (int x = 0; x < 120; ++x)
            if (lab.at(x, y)) lab.at(x, y) = 255;
    for (const auto& s : fit_segments(lab.view(), rig)) {
        CHECK_FALSE(s.directed);
        CHECK(s.normal_deg < 180.0);
    }
    // An empty map has no segments.
    Plane<std::uint8_t> empty(50, 40, 0);
    CHECK(fit_segments(empty.view(), rig).empty());
}
