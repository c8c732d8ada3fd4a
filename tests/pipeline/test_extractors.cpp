// SPDX-License-Identifier: MIT
// End-to-end checks of the reference extractors on hand-built scenes with known edges.
#include "synthetic.hpp"

#include "rfcam/pipeline/extractor.hpp"

#include <doctest/doctest.h>
#include <algorithm>
#include <cmath>
#include <map>
#include <random>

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

SceneSpec square_scene(double first_normal_deg, int sides, int scale = 1) {
    SceneSpec s;
    s.width = 160 * scale;
    s.height = 120 * scale;
    s.occluder = Polygon::regular({80.0 * scale + 0.3, 60.0 * scale + 0.3}, 30.0 * scale, sides, first_normal_deg);
    return s;
}

} // namespace

TEST_CASE("two-shot: axis-aligned square, exact edges and labels for 2, 4 and 8 LEDs") {
    for (Method m : {Method::TwoShotPaper, Method::TwoShot})
    for (int n : {2, 4, 8}) {
        CAPTURE(n);
        CAPTURE(method_name(m));
        const Rig rig = Rig::regular(n);
        const SceneSpec s = square_scene(0.0, 4);
        const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
        Frames f;
        f.m1 = m1.view();
        f.m2 = m2.view();
        const EdgeMap e = run(m, rig, f);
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
        // The noise-aware confidence pools 3x3 neighbourhoods: its step is a
        // pixel wider, so it is scored within 1 px.
        const Score sc = score(e, want, s, m == Method::TwoShotPaper ? 0 : 1, 1.5 * s.shadow_px);
        MESSAGE(method_name(m), " ", n, " LEDs: found ", sc.found, "/", sc.expected, ", spurious ", sc.spurious);
        CHECK(sc.expected > 0);
        CHECK(sc.correct_label == sc.matched);
        if (m == Method::TwoShotPaper) {
            CHECK(sc.found == sc.expected);
            CHECK(sc.spurious == 0);
        } else {
            CHECK(sc.found >= 0.95 * sc.expected);
            CHECK(sc.spurious <= 0.05 * sc.detected);
        }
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

namespace {
/// Recall and precision over the whole polygon within `tol` pixels.
struct PR {
    double recall, precision, label_accuracy;
};
PR pr(const EdgeMap& e, const SceneSpec& s, const Rig& rig, int tol = 1) {
    const Score sc = score(e, test::expected_edges(s, rig), s, tol, 1.5 * s.shadow_px);
    return {sc.expected ? double(sc.found) / sc.expected : 0.0,
            sc.detected ? double(sc.matched) / sc.detected : 0.0,
            sc.matched ? double(sc.correct_label) / sc.matched : 0.0};
}

/// A colorful checkerboard on the background (12 px squares, print-like colors).
std::vector<double> color_checker(int w, int h) {
    std::vector<double> t(static_cast<std::size_t>(3 * w * h));
    const double palette[4][3] = {{1.0, 0.6, 0.6}, {0.6, 1.0, 0.6}, {0.6, 0.6, 1.0}, {1.0, 1.0, 0.6}};
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const int c = ((x / 12) + 2 * (y / 12)) % 4;
            for (int k = 0; k < 3; ++k) t[static_cast<std::size_t>(3 * (y * w + x) + k)] = palette[c][k];
        }
    return t;
}
} // namespace

TEST_CASE("single-shot: neutral scene, octagon edges and labels") {
    const Rig rig = Rig::regular(8);
    SceneSpec s = square_scene(0.0, 8, 2);
    // Step 6 checks k = 5 pixels along the digital line (7.1 px for a
    // diagonal): the part of the shadow saturated enough (S > 0.3: hidden
    // from 3 of 8 LEDs, not just 1; 0.71 of the shadow width for a diagonal
    // edge) must be wider than that.
    s.shadow_px = 12.0;
    const ColorImage m1 = test::render(s, rig, 0.0);
    Frames f;
    f.m1 = m1.view();
    const EdgeMap e = run(Method::SingleShot, rig, f);
    const PR r = pr(e, s, rig);
    CHECK(r.recall >= 0.95);
    CHECK(r.precision >= 0.95);
    CHECK(r.label_accuracy == doctest::Approx(1.0));
}

TEST_CASE("two-shot cancels texture and ambient light - single-shot does not") {
    const Rig rig = Rig::regular(8);
    SceneSpec s = square_scene(0.0, 8);
    s.texture = color_checker(s.width, s.height);
    s.ambient = 0.1;
    const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    const EdgeMap e2 = run(Method::TwoShot, rig, f), e1 = run(Method::SingleShot, rig, f);
    const PR two = pr(e2, s, rig);
    CHECK(two.recall >= 0.98);
    CHECK(two.precision >= 0.98);
    // Texture modulates the confidence step, so at color boundaries the
    // neighbouring direction can respond more strongly: labels may be one
    // LED off there, never more.
    CHECK(two.label_accuracy >= 0.85);
    int far_off = 0;
    const ExpectedEdges want = test::expected_edges(s, rig);
    for (int y = 1; y < s.height - 1; ++y)
        for (int x = 1; x < s.width - 1; ++x) {
            const int g = e2.labels.at(x, y);
            bool corner = false;
            for (const Vec2& v : s.occluder.v) corner |= std::hypot(x - v.x, y - v.y) < 1.5 * s.shadow_px;
            if (!g || corner) continue;
            bool near = false;
            for (int dy = -1; dy <= 1; ++dy)
                for (int dx = -1; dx <= 1; ++dx) {
                    const int w = want.label[static_cast<std::size_t>((y + dy) * s.width + x + dx)];
                    const int d = (g - w + 8) % 8;
                    if (w && (d <= 1 || d == 7)) near = true;
                }
            far_off += !near;
        }
    CHECK(far_off == 0);
    // Away from the object and its shadows, D_HS cancels the texture's color
    // while the single image's saturation reads it as shadow.
    double sum2 = 0, sum1 = 0;
    int n = 0;
    for (int y = 0; y < 20; ++y)
        for (int x = 0; x < s.width; ++x, ++n) {
            sum2 += e2.confidence.at(x, y);
            sum1 += e1.confidence.at(x, y);
        }
    CHECK(sum2 / n < 0.01);
    CHECK(sum1 / n > 0.2);
}

TEST_CASE("conventional: N flash images and ambient") {
    for (int n : {4, 8}) {
        CAPTURE(n);
        const Rig rig = Rig::regular(n);
        SceneSpec s = square_scene(0.0, 4);
        s.ambient = 0.1;
        std::vector<ColorImage> flashes;
        for (int i = 0; i < n; ++i) flashes.push_back(test::render(s, rig, 0.0, i));
        const ColorImage ambient = test::render(s, rig, 0.0, -1, false, true);
        Frames f;
        for (const auto& im : flashes) f.flashes.push_back(im.view());
        f.ambient = ambient.view();
        const EdgeMap e = run(Method::Conventional, rig, f);
        const Score sc = score(e, test::expected_edges(s, rig), s, 0, 1.5 * s.shadow_px);
        CHECK(sc.found == sc.expected);
        CHECK(sc.spurious == 0);
        CHECK(sc.correct_label == sc.matched);
    }
}

TEST_CASE("feris: RGB flash and white images from a 3-LED rig") {
    Rig rig;
    rig.leds = {{0, 0}, {135, 120}, {225, 240}};
    const SceneSpec s = square_scene(0.0, 4);
    const ColorImage m1 = test::render(s, rig, 0.0);
    const ColorImage white = test::render(s, rig, 0.0, -1, true);
    Frames f;
    f.m1 = m1.view();
    f.white = white.view();
    const EdgeMap e = run(Method::Feris, rig, f);
    const PR r = pr(e, s, rig);
    CHECK(r.recall >= 0.9);
    CHECK(r.precision >= 0.95);
    // The left side's shadow comes from the red LED alone (normal 180, nearest LED at 135).
    CHECK(e.labels.at(51, 60) == 2);
}

TEST_CASE("extractors report bad inputs instead of failing") {
    const Rig rig = Rig::regular(8);
    std::string err;
    auto two = make_reference_extractor(Method::TwoShot, rig, {}, err);
    REQUIRE(two);
    const ColorImage a(20, 10), b(21, 10), tiny(2, 2);
    EdgeMap out;
    Frames f;
    CHECK(two->extract(f, out).find("missing M1") != std::string::npos);
    f.m1 = a.view();
    CHECK(two->extract(f, out).find("missing M2") != std::string::npos);
    f.m2 = b.view();
    CHECK(two->extract(f, out).find("21x10") != std::string::npos);
    f.m1 = tiny.view();
    CHECK(two->extract(f, out).find("3x3") != std::string::npos);
    auto conv = make_reference_extractor(Method::Conventional, rig, {}, err);
    Frames g;
    g.flashes = {a.view(), a.view()};
    CHECK(conv->extract(g, out).find("needs 8 flash images") != std::string::npos);
    CHECK_FALSE(make_reference_extractor(Method::Feris, rig, {}, err));
    CHECK(err.find("feris needs") != std::string::npos);
    Rig bad;
    CHECK_FALSE(make_reference_extractor(Method::TwoShot, bad, {}, err));
    CHECK(err.find("at least 2") != std::string::npos);
}

TEST_CASE("an extractor reused on frames of another size stays correct") {
    const Rig rig = Rig::regular(8);
    std::string err;
    auto ex = make_reference_extractor(Method::TwoShotPaper, rig, {}, err);
    EdgeMap out;
    for (int w : {160, 97, 160}) {
        SceneSpec s = square_scene(0.0, 4);
        s.width = w;
        s.occluder = Polygon::regular({w / 2.0 + 0.3, 60.3}, 25.0, 4, 0.0);
        const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
        Frames f;
        f.m1 = m1.view();
        f.m2 = m2.view();
        REQUIRE(ex->extract(f, out).empty());
        CHECK(out.labels.width() == w);
        const Score sc = score(out, test::expected_edges(s, rig), s, 0, 1.5 * s.shadow_px);
        CHECK(sc.found == sc.expected);
        CHECK(sc.spurious == 0);
    }
}

TEST_CASE("two-shot normalize: shadows on saturated surfaces keep their hue") {
    // A saturated green background: a shadow lit by the red half of the
    // ring reflects almost nothing of its hue, so the color check of plain
    // two-shot rejects it; dividing by M1 + M2 removes the surface color.
    const Rig rig = Rig::regular(8);
    SceneSpec s = square_scene(0.0, 8);
    s.texture.assign(static_cast<std::size_t>(3 * s.width * s.height), 0.0);
    for (std::size_t i = 0; i < s.texture.size(); i += 3) s.texture[i] = 0.15, s.texture[i + 1] = 1.0, s.texture[i + 2] = 0.2;
    const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    ExtractorParams plain, norm;
    norm.two_shot_paper.normalize = true;
    std::string err;
    auto a = make_reference_extractor(Method::TwoShotPaper, rig, plain, err);
    auto b = make_reference_extractor(Method::TwoShotPaper, rig, norm, err);
    auto c = make_reference_extractor(Method::TwoShot, rig, plain, err);
    EdgeMap ea, eb, ec;
    REQUIRE(a->extract(f, ea).empty());
    REQUIRE(b->extract(f, eb).empty());
    REQUIRE(c->extract(f, ec).empty());
    const PR pa = pr(ea, s, rig), pb = pr(eb, s, rig), pc = pr(ec, s, rig);
    MESSAGE("recall plain ", pa.recall, ", normalized ", pb.recall, ", noise-aware ", pc.recall);
    // The noise-aware method judges the shadow by the light's color too.
    CHECK(pc.recall >= 0.9);
    CHECK(pc.precision >= 0.95);
    CHECK(pc.recall > pa.recall + 0.1);
    CHECK(pb.recall >= 0.95);
    CHECK(pb.precision >= 0.95);
    CHECK(pb.label_accuracy >= 0.95);
    CHECK(pb.recall > pa.recall + 0.1);
}

TEST_CASE("two-shot (noise-aware): sensor noise on a dark background gives no edges, Equation 1 gives many") {
    // A gray square in front of a black background (albedo 0.03: codes of
    // about 7), both frames with independent noise of sigma 2 codes, and a
    // noise curve that says so.
    const Rig rig = Rig::regular(8);
    SceneSpec s = square_scene(0.0, 8);
    s.background_albedo = 0.03;
    ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
    std::mt19937 rng(7);
    std::normal_distribution<double> n(0.0, 2.0);
    for (ColorImage* im : {&m1, &m2})
        for (std::uint8_t& v : im->pixels) v = static_cast<std::uint8_t>(std::clamp(std::lround(v + n(rng)), 0L, 255L));
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    NoiseCurve curve;
    curve.level = {0.0f, 255.0f};
    for (auto& sg : curve.sigma) sg = {2.0f, 2.0f};
    ExtractorParams p;
    p.two_shot.noise = NoiseModel::fit(curve);
    auto far_from_square = [&](const EdgeMap& e) {
        int count = 0;
        for (int y = 0; y < s.height; ++y)
            for (int x = 0; x < s.width; ++x) {
                if (!e.labels.at(x, y)) continue;
                bool near = false;
                for (int dy = -8; dy <= 8 && !near; ++dy)
                    for (int dx = -8; dx <= 8 && !near; ++dx)
                        near = s.occluder.contains(x + dx, y + dy) != s.occluder.contains(x, y);
                count += !near;
            }
        return count;
    };
    std::string err;
    auto na = make_reference_extractor(Method::TwoShot, rig, p, err);
    auto paper = make_reference_extractor(Method::TwoShotPaper, rig, p, err);
    EdgeMap ea, ep;
    REQUIRE(na->extract(f, ea).empty());
    REQUIRE(paper->extract(f, ep).empty());
    const int fa = far_from_square(ea), fp = far_from_square(ep);
    MESSAGE("edge pixels away from the square: noise-aware ", fa, ", Equation 1 ", fp);
    CHECK(fa <= 5);
    CHECK(fp > 100 * std::max(fa, 1));
    // Where the confidence is not significant it is exactly 0.
    int zero = 0;
    for (int y = 0; y < s.height; ++y)
        for (int x = 0; x < s.width; ++x) zero += ea.confidence.at(x, y) == 0.0f;
    CHECK(zero > s.width * s.height / 2);
}
