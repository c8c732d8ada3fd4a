// SPDX-License-Identifier: MIT
// End-to-end checks of the reference extractors on hand-built scenes with known edges.
#include "synthetic.hpp"

#include "rfcam/pipeline/extractor.hpp"

#include <doctest/doctest.h>
#include <map>

using namespace rfcam;
using rfcam::test::ExpectedEdges;
using rfcam::test::Polygon;
using rfcam::test::SceneSpec;

namespace {

struct Score {
    int expected = 0, found = 0, detected = 0, correct_label = 0, matched = 0, spurious = 0;
};

/// Compares detections with expected edge pixels within `tol` pixels
/// (Chebyshev), ignoring expected pixels within `corner_margin` of a vertex.
Score score(const EdgeMap& got, const ExpectedEdges& want, const SceneSpec& s, int tol, double corner_margin) {
    Score sc;
    auto near_corner = [&](int x, int y) {
        for (const Vec2& v : s.occluder.v)
            if (std::hypot(x - v.x, y - v.y) < corner_margin) return true;
        return false;
    };
    auto idx = [&](int x, int y) { return static_cast<std::size_t>(y * s.width + x); };
    for (int y = 0; y < s.height; ++y) {
        for (int x = 0; x < s.width; ++x) {
            const std::uint8_t w = want.label[idx(x, y)];
            const std::uint8_t g = got.labels.at(x, y);
            if (w && !near_corner(x, y)) {
                ++sc.expected;
                bool f = false;
                for (int dy = -tol; dy <= tol && !f; ++dy)
                    for (int dx = -tol; dx <= tol && !f; ++dx)
                        if (got.labels.contains(x + dx, y + dy) && got.labels.at(x + dx, y + dy)) f = true;
                sc.found += f;
            }
            if (g && !near_corner(x, y)) {
                ++sc.detected;
                int best = -1, bestd = 1 << 30;
                for (int dy = -tol; dy <= tol; ++dy)
                    for (int dx = -tol; dx <= tol; ++dx) {
                        const int qx = x + dx, qy = y + dy;
                        if (qx < 0 || qy < 0 || qx >= s.width || qy >= s.height) continue;
                        if (want.label[idx(qx, qy)] && dx * dx + dy * dy < bestd)
                            bestd = dx * dx + dy * dy, best = want.label[idx(qx, qy)];
                    }
                if (best < 0) {
                    ++sc.spurious;
                } else {
                    ++sc.matched;
                    sc.correct_label += (best == g);
                }
            }
        }
    }
    return sc;
}

EdgeMap run(Method m, const Rig& rig, const Frames& f) {
    std::string err;
    auto ex = make_reference_extractor(m, rig, ExtractorParams{}, err);
    REQUIRE_MESSAGE(ex, err);
    EdgeMap out;
    const std::string e = ex->extract(f, out);
    REQUIRE_MESSAGE(e.empty(), e);
    return out;
}

SceneSpec square_scene(double first_normal_deg, int sides) {
    SceneSpec s;
    s.width = 160;
    s.height = 120;
    s.occluder = Polygon::regular({80.3, 60.3}, 30.0, sides, first_normal_deg);
    return s;
}

} // namespace

TEST_CASE("two-shot: axis-aligned square, exact edges and labels for 2, 4 and 8 LEDs") {
    for (int n : {2, 4, 8}) {
        CAPTURE(n);
        const Rig rig = Rig::regular(n);
        const SceneSpec s = square_scene(0.0, 4);
        const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
        Frames f;
        f.m1 = m1.view();
        f.m2 = m2.view();
        const EdgeMap e = run(Method::TwoShot, rig, f);
        ExpectedEdges want = test::expected_edges(s, rig);
        // With 2 LEDs (0 and 180 degrees) the top and bottom sides cast no shadow.
        if (n == 2)
            for (int y = 0; y < s.height; ++y)
                for (int x = 0; x < s.width; ++x) {
                    auto& l = want.label[static_cast<std::size_t>(y * s.width + x)];
                    if (l && angle_distance_deg(s.occluder.nearest_side_normal_deg(x, y),
                                                rig.leds[l - 1u].angle_deg) > 45.0)
                        l = 0;
                }
        // Within a shadow width of a corner, the shadows of different LEDs
        // overlap in partial regions whose boundaries are real confidence
        // steps; the exact comparison covers the straight sides.
        const Score sc = score(e, want, s, 0, 1.5 * s.shadow_px);
        CHECK(sc.expected > 0);
        CHECK(sc.found == sc.expected);
        CHECK(sc.spurious == 0);
        CHECK(sc.correct_label == sc.matched);
    }
}

TEST_CASE("two-shot: octagon, all 8 orientations labelled correctly") {
    const Rig rig = Rig::regular(8);
    const SceneSpec s = square_scene(0.0, 8);
    const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    const EdgeMap e = run(Method::TwoShot, rig, f);
    const ExpectedEdges want = test::expected_edges(s, rig);
    const Score sc = score(e, want, s, 1, 1.5 * s.shadow_px);
    CHECK(sc.found >= 0.97 * sc.expected);
    CHECK(sc.spurious <= 0.02 * sc.detected);
    CHECK(sc.correct_label == sc.matched);
    std::map<int, int> per_label;
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x)
            if (e.labels.at(x, y)) ++per_label[e.labels.at(x, y)];
    CHECK(per_label.size() == 8);
    for (auto [label, count] : per_label) {
        CAPTURE(label);
        CHECK(count >= 10);
    }
}
