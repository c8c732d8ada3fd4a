// SPDX-License-Identifier: MIT
// Hysteresis keeps weak candidates only when 8-connected to a strong one.
#include "rfcam/pipeline/hysteresis.hpp"

#include <doctest/doctest.h>

using namespace rfcam;

TEST_CASE("weak chains survive through a strong pixel, isolated weak ones do not") {
    Plane<std::uint8_t> labels(8, 6, 0);
    Plane<float> strength(8, 6, 0.0f);
    auto set = [&](int x, int y, std::uint8_t l, float s) { labels.at(x, y) = l, strength.at(x, y) = s; };
    // A diagonal chain: strong at (1,1), weak at (2,2), (3,3) (8-connected).
    set(1, 1, 3, 0.9f);
    set(2, 2, 3, 0.3f);
    set(3, 3, 4, 0.3f);
    // An isolated weak pair.
    set(6, 0, 1, 0.3f);
    set(6, 1, 1, 0.3f);
    // A candidate below low next to the strong pixel: dropped, and it breaks nothing.
    set(0, 1, 2, 0.05f);
    HysteresisScratch scratch;
    hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch);
    CHECK(labels.at(1, 1) == 3);
    CHECK(labels.at(2, 2) == 3);
    CHECK(labels.at(3, 3) == 4);
    CHECK(strength.at(3, 3) == doctest::Approx(0.3));
    CHECK(labels.at(6, 0) == 0);
    CHECK(labels.at(6, 1) == 0);
    CHECK(strength.at(6, 1) == 0.0f);
    CHECK(labels.at(0, 1) == 0);
    // Running again on the result changes nothing (scratch is reused).
    hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch);
    CHECK(labels.at(3, 3) == 4);
}

namespace {

/// A frame of `w` x `h` with weak candidates of label 1 (direction +x) at
/// the pixels listed, and the confidence given per column.
struct ChainFrame {
    Plane<std::uint8_t> labels;
    Plane<float> strength, confidence;
    ChainFrame(int w, int h) : labels(w, h, 0), strength(w, h, 0.0f), confidence(w, h, 0.0f) {}
    void weak(int x, int y) { labels.at(x, y) = 1, strength.at(x, y) = 0.2f; }
    void column(int x, float c) {
        for (int y = 0; y < confidence.height(); ++y) confidence.at(x, y) = c;
    }
    int kept() {
        ChainRule rule;
        rule.min_pixels = 8;
        const Vec2 steps[] = {{1, 0}, {0, 1}};
        const ChainTest chains(rule, steps);
        HysteresisScratch scratch;
        hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch, &chains, confidence.view());
        int n = 0;
        for (int y = 0; y < labels.height(); ++y)
            for (int x = 0; x < labels.width(); ++x) n += labels.at(x, y) != 0;
        return n;
    }
};

} // namespace

TEST_CASE("chain rule: a long weak line beside a narrow shadow is kept, without the shadow's far side it is not") {
    // A vertical line of 10 weak pixels at x = 5 (no strong pixel), direction +x.
    auto line = [](int length) {
        ChainFrame f(20, 16);
        for (int y = 2; y < 2 + length; ++y) f.weak(5, y);
        return f;
    };
    SUBCASE("a one-pixel shadow: the confidence falls right after it") {
        ChainFrame f = line(10);
        f.column(6, 0.1f); // the shadow; beyond it 0
        CHECK(f.kept() == 10);
    }
    SUBCASE("a wider shadow: the fall within 3 steps counts, a fall 4 steps out does not") {
        ChainFrame f = line(10);
        for (int x = 6; x <= 8; ++x) f.column(x, 0.1f); // conf(p + 4 s) = 0 < 0.7 conf(p + 3 s)
        CHECK(f.kept() == 10);
        ChainFrame g = line(10);
        for (int x = 6; x <= 9; ++x) g.column(x, 0.1f); // the first fall is from p + 4 s to p + 5 s
        CHECK(g.kept() == 0);
    }
    SUBCASE("a plateau, as beside a crease: no fall, dropped") {
        ChainFrame f = line(10);
        for (int x = 6; x < 20; ++x) f.column(x, 0.1f);
        CHECK(f.kept() == 0);
    }
    SUBCASE("a fall to 0.71 of the value is not a fall (drop 0.7)") {
        ChainFrame f = line(10);
        f.column(6, 0.1f);
        for (int x = 7; x < 20; ++x) f.column(x, 0.071f);
        CHECK(f.kept() == 0);
    }
    SUBCASE("shorter than min_pixels: dropped") {
        ChainFrame f = line(7);
        f.column(6, 0.1f);
        CHECK(f.kept() == 0);
    }
    SUBCASE("95 percent: one pixel of 20 without the fall is allowed, two are not") {
        ChainFrame f(20, 26);
        for (int y = 2; y < 22; ++y) f.weak(5, y);
        f.column(6, 0.1f);
        f.confidence.at(7, 10) = 0.1f; // (5, 10): conf 0.1 from p + s to p + 4 s, then 0 at p + 5 s
        f.confidence.at(8, 10) = 0.1f;
        f.confidence.at(9, 10) = 0.1f;
        ChainFrame g = f;
        CHECK(f.kept() == 20);
        for (int x = 7; x <= 9; ++x) g.confidence.at(x, 11) = 0.1f;
        CHECK(g.kept() == 0);
    }
    SUBCASE("a compact blob is not a line: dropped") {
        ChainFrame f(20, 16);
        for (int y = 4; y < 7; ++y)
            for (int x = 4; x < 7; ++x) f.weak(x, y); // 9 pixels, bounding box 3 < 0.7 * 9
        f.column(7, 0.1f);
        for (int x = 4; x < 7; ++x) f.column(x, 0.1f); // every pixel's fall is from x = 7 to 8
        CHECK(f.kept() == 0);
    }
    SUBCASE("a long chain need not be straight (24 pixels or more)") {
        // A square outline of side 7: 24 pixels, bounding box 7 < 0.7 * 24.
        ChainFrame f(20, 16);
        for (int i = 0; i < 7; ++i) f.weak(4 + i, 4), f.weak(4 + i, 10), f.weak(4, 4 + i), f.weak(10, 4 + i);
        // Every other column lit: each pixel's confidence falls within 2 steps.
        for (int x = 1; x < 20; x += 2) f.column(x, 0.1f);
        CHECK(f.kept() == 24);
    }
    SUBCASE("the rule off (min_pixels 0) keeps nothing without a strong pixel") {
        ChainFrame f = line(10);
        f.column(6, 0.1f);
        const ChainTest off(ChainRule{}, std::vector<Vec2>{{1, 0}});
        HysteresisScratch scratch;
        hysteresis(f.labels.view(), f.strength.view(), 0.1f, 0.5f, scratch, &off, f.confidence.view());
        CHECK(f.labels.at(5, 5) == 0);
    }
}

TEST_CASE("a seed reaches across a one-pixel gap along its edge, not across it, nor to another direction") {
    ChainRule rule;
    rule.min_pixels = 8;
    rule.bridge_px = 2;
    // Label 1: direction +x (a vertical edge, its tangent along y); label 2: +y.
    const Vec2 steps[] = {{1, 0}, {0, 1}};
    const ChainTest chains(rule, steps);
    CHECK(chains.bridge_px() == 2);
    CHECK(chains.bridges(0, 2, 1, 1));        // along the tangent, over one pixel
    CHECK(chains.bridges(1, 2, 1, 1));        // within a pixel of the tangent line
    CHECK(chains.bridges(-1, -2, 1, 1));      // symmetric
    CHECK_FALSE(chains.bridges(2, 0, 1, 1));  // across: a parallel edge two pixels over
    CHECK_FALSE(chains.bridges(2, 2, 1, 1));
    CHECK_FALSE(chains.bridges(0, 2, 1, 2));  // directions 90 degrees apart
    CHECK(chains.bridges(2, 0, 2, 2));        // label 2's tangent is along x
    CHECK(ChainTest(ChainRule{8, 0.7f, 0.95f, 3, 0.7f, 1}, steps).bridge_px() == 0); // 1 is the 8 neighbours
    CHECK(ChainTest(ChainRule{0, 0.7f, 0.95f, 3, 0.7f, 2}, steps).bridge_px() == 0); // the chain rule off: no bridges

    auto run = [&](int bridge_px) {
        Plane<std::uint8_t> labels(12, 12, 0);
        Plane<float> strength(12, 12, 0.0f), confidence(12, 12, 0.0f);
        auto set = [&](int x, int y, std::uint8_t l, float s) { labels.at(x, y) = l, strength.at(x, y) = s; };
        set(5, 2, 1, 0.9f); // the seed
        set(5, 3, 1, 0.2f);
        set(5, 5, 1, 0.2f); // beyond a one-pixel gap at (5, 4), along the edge
        set(5, 6, 1, 0.2f);
        set(7, 3, 1, 0.2f); // two pixels across: not the same edge
        set(5, 8, 2, 0.2f); // beyond a gap but of another direction
        ChainRule r = rule;
        r.bridge_px = bridge_px;
        const ChainTest c(r, steps);
        HysteresisScratch scratch;
        hysteresis(labels.view(), strength.view(), 0.1f, 0.5f, scratch, &c, confidence.view());
        return labels;
    };
    const Plane<std::uint8_t> on = run(2), off = run(0);
    CHECK(on.at(5, 3) == 1);
    CHECK(on.at(5, 5) == 1);
    CHECK(on.at(5, 6) == 1);
    CHECK(on.at(7, 3) == 0);
    CHECK(on.at(5, 8) == 0);
    CHECK(off.at(5, 3) == 1);
    CHECK(off.at(5, 5) == 0); // without the reach, the piece beyond the gap is too short for a chain
    CHECK(off.at(5, 6) == 0);
}
