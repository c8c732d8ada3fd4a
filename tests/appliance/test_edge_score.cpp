// SPDX-License-Identifier: MIT
// Edge scoring: the thinning of both maps to 8-connected one-pixel lines, and
// one-to-one matching on slanted edges.
#include "edge_score.hpp"

#include <doctest/doctest.h>

#include <cmath>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

using namespace rfcam;

namespace {

using Mask = Plane<std::uint8_t>;

/// A mask from rows of text: '.' background, any other character an edge of value 255.
Mask from_art(const std::vector<std::string>& rows) {
    Mask m(static_cast<int>(rows.front().size()), static_cast<int>(rows.size()));
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x)
            if (rows[static_cast<std::size_t>(y)][static_cast<std::size_t>(x)] != '.') m.at(x, y) = 255;
    return m;
}

std::vector<std::string> to_art(const Mask& m) {
    std::vector<std::string> rows(static_cast<std::size_t>(m.height()), std::string(static_cast<std::size_t>(m.width()), '.'));
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x)
            if (m.at(x, y)) rows[static_cast<std::size_t>(y)][static_cast<std::size_t>(x)] = '#';
    return rows;
}

int count(const Mask& m) {
    int n = 0;
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) n += m.at(x, y) != 0;
    return n;
}

int column_count(const Mask& m, int x) {
    int n = 0;
    for (int y = 0; y < m.height(); ++y) n += m.at(x, y) != 0;
    return n;
}

int row_count(const Mask& m, int y) {
    int n = 0;
    for (int x = 0; x < m.width(); ++x) n += m.at(x, y) != 0;
    return n;
}

bool on(const Mask& m, int x, int y) { return m.contains(x, y) && m.at(x, y) != 0; }

/// 8-connected components.
int components(const Mask& m) {
    Plane<std::uint8_t> seen(m.width(), m.height());
    int n = 0;
    std::vector<std::pair<int, int>> stack;
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!m.at(x, y) || seen.at(x, y)) continue;
            ++n;
            seen.at(x, y) = 1;
            stack.assign(1, {x, y});
            while (!stack.empty()) {
                const auto [px, py] = stack.back();
                stack.pop_back();
                for (int dy = -1; dy <= 1; ++dy)
                    for (int dx = -1; dx <= 1; ++dx)
                        if (on(m, px + dx, py + dy) && !seen.at(px + dx, py + dy)) {
                            seen.at(px + dx, py + dy) = 1;
                            stack.emplace_back(px + dx, py + dy);
                        }
            }
        }
    return n;
}

/// Pixels with two orthogonal 4-neighbours whose shared diagonal is background.
int staircase_corners(const Mask& m) {
    int n = 0;
    for (int y = 0; y < m.height(); ++y)
        for (int x = 0; x < m.width(); ++x) {
            if (!m.at(x, y)) continue;
            const bool N = on(m, x, y - 1), E = on(m, x + 1, y), S = on(m, x, y + 1), W = on(m, x - 1, y);
            n += (N && E && !on(m, x + 1, y - 1)) || (E && S && !on(m, x + 1, y + 1)) ||
                 (S && W && !on(m, x - 1, y + 1)) || (W && N && !on(m, x - 1, y - 1));
        }
    return n;
}

/// The 4-connected staircase of a shallow line through (x0, y0) with the given
/// slope: the pixel below the line in every column of [x0, x1], plus the
/// riser pixel where the next column is one row lower (like the ground truth
/// of a slanted depth edge).
Mask staircase(int w, int h, int x0, int x1, double y0, double slope) {
    Mask m(w, h);
    auto row = [&](int x) { return static_cast<int>(std::floor(y0 + slope * (x - x0))); };
    for (int x = x0; x <= x1; ++x) {
        m.at(x, row(x)) = 255;
        if (x < x1)
            for (int y = row(x) + 1; y <= row(x + 1); ++y) m.at(x, y) = 255;
    }
    return m;
}

/// The 8-connected (Bresenham, rounded) line of the same segment.
Mask bresenham(int w, int h, int x0, int x1, double y0, double slope, std::uint8_t value) {
    Mask m(w, h);
    for (int x = x0; x <= x1; ++x) m.at(x, static_cast<int>(std::floor(y0 + slope * (x - x0) + 0.5))) = value;
    return m;
}

std::vector<std::string> thinned(const std::vector<std::string>& art) {
    Mask m = from_art(art);
    thin_edge_mask(m.view());
    return to_art(m);
}

} // namespace

TEST_CASE("thin_edge_mask: isolated pixels and 1- or 2-pixel segments stay") {
    const std::vector<std::string> art = {
        "...........",
        ".#...##..#.",
        ".........#.",
        "..#........",
        "...#....#..",
        ".......#...",
        "...........",
    };
    Mask m = from_art(art);
    CHECK(thin_edge_mask(m.view()) == 0);
    CHECK(to_art(m) == art);
    CHECK(count(m) == 9);
    // A lone pixel on the border too.
    Mask corner(3, 3);
    corner.at(0, 0) = 7;
    CHECK(thin_edge_mask(corner.view()) == 0);
    CHECK(corner.at(0, 0) == 7);
}

TEST_CASE("thin_edge_mask: straight horizontal, vertical and 45-degree lines are unchanged") {
    const std::vector<std::string> art = {
        "....................",
        ".##########.......#.",
        "..................#.",
        ".#.......#........#.",
        "..#.......#.......#.",
        "...#.......#......#.",
        "....#.......#.....#.",
        ".....#.......#....#.",
        "......#......#....#.",
        ".......#....#.......",
        "...........#........",
        "..........#.........",
        "....................",
    };
    Mask m = from_art(art);
    const std::vector<std::string> before = to_art(m);
    CHECK(thin_edge_mask(m.view()) == 0);
    CHECK(to_art(m) == before);
}

TEST_CASE("thin_edge_mask: a 4-connected staircase becomes one pixel per column (shallow) or row (steep)") {
    // 30 degrees: about 1.58 pixels per column before, exactly one after.
    const double slope = std::tan(30.0 * 3.14159265358979 / 180.0);
    Mask m = staircase(64, 48, 3, 58, 5.3, slope);
    REQUIRE(staircase_corners(m) > 20);
    const int before = count(m);
    const int removed = thin_edge_mask(m.view());
    CHECK(removed == before - 56);
    CHECK(count(m) == 56);
    for (int x = 3; x <= 58; ++x) {
        CAPTURE(x);
        CHECK(column_count(m, x) == 1);
    }
    CHECK(components(m) == 1);
    CHECK(staircase_corners(m) == 0);
    // The two ends stay where they were.
    CHECK(on(m, 3, 5));
    CHECK(on(m, 58, static_cast<int>(std::floor(5.3 + slope * 55))));

    // 60 degrees (the transpose): one pixel per row.
    Mask t(48, 64);
    for (int y = 0; y < 48; ++y)
        for (int x = 0; x < 64; ++x) t.at(y, x) = staircase(64, 48, 3, 58, 5.3, slope).at(x, y);
    thin_edge_mask(t.view());
    for (int y = 3; y <= 58; ++y) {
        CAPTURE(y);
        CHECK(row_count(t, y) == 1);
    }
    CHECK(components(t) == 1);
    CHECK(staircase_corners(t) == 0);

    // A pure 4-connected 45-degree staircase becomes the 8-connected diagonal.
    CHECK(thinned({
              "#.....",
              "##....",
              ".##...",
              "..##..",
              "...##.",
              "......",
          }) == std::vector<std::string>{
                    "#.....",
                    ".#....",
                    "..#...",
                    "...#..",
                    "....#.",
                    "......",
                });
}

TEST_CASE("thin_edge_mask: two-pixel-thick lines become one pixel thick") {
    Mask h(40, 10);
    for (int x = 2; x <= 37; ++x) h.at(x, 4) = h.at(x, 5) = 255;
    thin_edge_mask(h.view());
    for (int x = 3; x <= 36; ++x) {
        CAPTURE(x);
        CHECK(column_count(h, x) == 1);
    }
    CHECK(components(h) == 1);
    CHECK(staircase_corners(h) == 0);

    Mask v(10, 40);
    for (int y = 2; y <= 37; ++y) v.at(4, y) = v.at(5, y) = 255;
    thin_edge_mask(v.view());
    for (int y = 3; y <= 36; ++y) {
        CAPTURE(y);
        CHECK(row_count(v, y) == 1);
    }
    CHECK(components(v) == 1);

    // A slanted detection two pixels thick in places: one pixel per column after.
    const double slope = 0.4;
    Mask s = bresenham(60, 40, 2, 57, 8.2, slope, 255);
    for (int x = 10; x <= 40; ++x)
        s.at(x, static_cast<int>(std::floor(8.2 + slope * (x - 2) + 0.5)) + 1) = 255;
    thin_edge_mask(s.view());
    for (int x = 2; x <= 57; ++x) {
        CAPTURE(x);
        CHECK(column_count(s, x) == 1);
    }
    CHECK(components(s) == 1);
    CHECK(staircase_corners(s) == 0);

    // A 2x2 block keeps a pixel (Zhang-Suen would erase it).
    Mask b = from_art({"....", ".##.", ".##.", "...."});
    thin_edge_mask(b.view());
    CHECK(count(b) == 1);
}

TEST_CASE("thin_edge_mask: endpoints stay and kept pixels keep their labels") {
    // An L-shaped 3-pixel segment loses its corner, not its ends.
    CHECK(thinned({"....", ".##.", "..#.", "...."}) == std::vector<std::string>{"....", ".#..", "..#.", "...."});
    // A line with a hook at its end: both ends stay.
    Mask m = from_art({
        "..........",
        ".##.......",
        "..#######.",
        "..........",
    });
    thin_edge_mask(m.view());
    CHECK(on(m, 1, 1));
    CHECK(on(m, 8, 2));
    CHECK(components(m) == 1);
    CHECK(staircase_corners(m) == 0);

    // Labels: every kept pixel keeps its value (1..N LED labels, 255 unlabeled).
    Mask l(12, 6);
    for (int x = 1; x <= 10; ++x) {
        l.at(x, 2) = static_cast<std::uint8_t>(x <= 5 ? 3 : 255);
        l.at(x, 3) = 6;
    }
    thin_edge_mask(l.view());
    for (int x = 2; x <= 9; ++x) CHECK(column_count(l, x) == 1);
    for (int y = 0; y < l.height(); ++y)
        for (int x = 0; x < l.width(); ++x) {
            if (!l.at(x, y)) continue;
            CAPTURE(x);
            CAPTURE(y);
            CHECK(l.at(x, y) == (y == 3 ? 6 : x <= 5 ? 3 : 255));
        }
}

TEST_CASE("thin_edge_mask: random masks keep their 8-connected components and thin once") {
    std::uint32_t state = 12345u;
    auto next = [&] { return state = state * 1664525u + 1013904223u; };
    for (int trial = 0; trial < 200; ++trial) {
        CAPTURE(trial);
        Mask m(24, 20);
        const std::uint32_t density = 20u + static_cast<std::uint32_t>(trial % 5) * 10u; // percent
        for (int y = 0; y < m.height(); ++y)
            for (int x = 0; x < m.width(); ++x)
                if ((next() >> 8) % 100u < density) m.at(x, y) = static_cast<std::uint8_t>(1 + (next() >> 8) % 255u);
        const Mask before = m;
        const int components_before = components(m);
        const int removed = thin_edge_mask(m.view());
        CHECK(count(m) == count(before) - removed);
        CHECK(components(m) == components_before);
        for (int y = 0; y < m.height(); ++y)
            for (int x = 0; x < m.width(); ++x)
                if (m.at(x, y)) CHECK(m.at(x, y) == before.at(x, y));
        Mask again = m;
        CHECK(thin_edge_mask(again.view()) == 0);
    }
}

TEST_CASE("score_edges: a staircase ground truth against the Bresenham line of the same edge scores 1") {
    const int w = 80, h = 60, x0 = 4, x1 = 74;
    const double y0 = 6.4, slope = std::tan(30.0 * 3.14159265358979 / 180.0);
    const Mask gt = staircase(w, h, x0, x1, y0, slope);
    Mask gt_labels(w, h);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (gt.at(x, y)) gt_labels.at(x, y) = 2;
    const Mask det = bresenham(w, h, x0, x1, y0, slope, 2);

    const EdgeScore s = score_edges(det.view(), gt.view(), gt_labels.view(), 8);
    CHECK(s.detected_raw == x1 - x0 + 1);
    CHECK(s.detected == x1 - x0 + 1);
    CHECK(s.truth_raw > s.truth);
    CHECK(s.truth == x1 - x0 + 1);
    CHECK(s.matched == s.truth);
    CHECK(s.precision == doctest::Approx(1.0));
    CHECK(s.recall == doctest::Approx(1.0));
    CHECK(s.f1 == doctest::Approx(1.0));
    CHECK(s.labelled == s.matched);
    CHECK(s.orientation_accuracy == doctest::Approx(1.0));

    // Without thinning the staircase's risers count as misses.
    const EdgeScore raw = score_edges(det.view(), gt.view(), gt_labels.view(), 8, 2.0, false);
    CHECK(raw.detected == s.detected_raw);
    CHECK(raw.truth == s.truth_raw);
    CHECK(raw.precision == doctest::Approx(1.0));
    CHECK(raw.recall < 0.7);
    CHECK(raw.f1 < s.f1);

    // Thinning both sides leaves a thin pair alone.
    const EdgeScore same = score_edges(det.view(), det.view(), gt_labels.view(), 8);
    CHECK(same.detected == same.detected_raw);
    CHECK(same.truth == same.truth_raw);
    CHECK(same.f1 == doctest::Approx(1.0));
}

TEST_CASE("score_edges: recall by the width of the shadow at the true edge") {
    // Three vertical true edges whose shadows are 1, 2 and 4 px wide; the map
    // finds the 4 px one whole, half of the 2 px one and none of the 1 px one.
    const int w = 40, h = 20;
    Mask gt(w, h), gt_labels(w, h), det(w, h);
    Plane<float> width(w, h);
    width.fill(0.0f);
    const int xs[3] = {5, 18, 31};
    const float widths[3] = {1.0f, 2.0f, 4.0f};
    for (int e = 0; e < 3; ++e)
        for (int y = 0; y < h; ++y) {
            gt.at(xs[e], y) = 255, gt_labels.at(xs[e], y) = 1;
            width.at(xs[e], y) = widths[e];
            if (e == 2 || (e == 1 && y < h / 2)) det.at(xs[e] + 1, y) = 1;
        }
    const EdgeScore s = score_edges(det.view(), gt.view(), gt_labels.view(), 8, 2.0, true, width.view());
    CHECK(s.truth == 3 * h);
    CHECK(s.truth_by_width[0] == h);
    CHECK(s.truth_by_width[1] == h);
    CHECK(s.truth_by_width[2] == h);
    CHECK(s.matched_by_width[0] == 0);
    CHECK(s.matched_by_width[1] == h / 2);
    CHECK(s.matched_by_width[2] == h);
    CHECK(s.recall_by_width(1) == doctest::Approx(0.5));
    CHECK(s.matched == s.matched_by_width[0] + s.matched_by_width[1] + s.matched_by_width[2]);
    // Widths under 1 px (sub-pixel shadows) count with the 1 px class.
    CHECK(EdgeScore::width_class(0.4f) == 0);
    CHECK(EdgeScore::width_class(2.9f) == 1);
    CHECK(EdgeScore::width_class(3.0f) == 2);
    // Without the plane the classes stay empty and nothing else changes.
    const EdgeScore plain = score_edges(det.view(), gt.view(), gt_labels.view(), 8);
    CHECK(plain.truth_by_width[0] + plain.truth_by_width[1] + plain.truth_by_width[2] == 0);
    CHECK(plain.matched == s.matched);
    CHECK(plain.f1 == doctest::Approx(s.f1));
}
