// SPDX-License-Identifier: MIT
// The fast path against the scalar reference (hs_plane = hexagon): equal
// label maps, strengths and confidence, for every instruction set present,
// any thread count, odd sizes, both channel orders and irregular rigs.
#include "synthetic.hpp"

#include "rfcam/pipeline/extractor.hpp"
#include "rfcam/pipeline/fast.hpp"

#include <doctest/doctest.h>
#include <random>
#include <tuple>

using namespace rfcam;

namespace {

ExtractorParams hexagon_params(bool thin = true, bool normalize = false) {
    ExtractorParams p;
    p.thin = thin;
    p.two_shot_paper.normalize = normalize;
    p.two_shot_paper.hs_plane = HsPlane::Hexagon;
    p.single_shot.hs_plane = HsPlane::Hexagon;
    return p;
}

std::vector<std::string> available_isas() {
    std::vector<std::string> isas{"scalar"};
    std::string err;
    for (const char* isa : {"avx2", "avx512", "neon", "neon-simde"}) {
        FastOptions o;
        o.isa = isa;
        if (make_fast_extractor(Method::TwoShot, Rig::regular(8), hexagon_params(), o, err)) isas.push_back(isa);
    }
    return isas;
}

/// A textured, noisy scene: a polygon over a colored checkerboard, with
/// per-pixel noise so that ties are rare but real structure is everywhere.
struct Pair {
    ColorImage m1, m2;
};
Pair noisy_scene(const Rig& rig, int w, int h, int sides, unsigned seed) {
    test::SceneSpec s;
    s.width = w;
    s.height = h;
    s.shadow_px = 6;
    s.ambient = 0.05;
    s.occluder = test::Polygon::regular({w * 0.5 + 0.3, h * 0.5 + 0.3}, std::min(w, h) * 0.3, sides, 10.0 * seed);
    s.texture.resize(static_cast<std::size_t>(3 * w * h));
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(0.55, 1.0);
    double cell[8][3];
    for (auto& c : cell)
        for (double& v : c) v = u(rng);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            for (int k = 0; k < 3; ++k)
                s.texture[static_cast<std::size_t>(3 * (y * w + x) + k)] = cell[(x / 9 + 3 * (y / 7)) % 8][k];
    Pair p{test::render(s, rig, 0.0), test::render(s, rig, 180.0)};
    std::normal_distribution<double> noise(0.0, 2.0);
    for (ColorImage* im : {&p.m1, &p.m2})
        for (auto& v : im->pixels) v = static_cast<std::uint8_t>(std::clamp(v + noise(rng), 0.0, 255.0));
    return p;
}

struct Diff {
    int label_pixels = 0, edge_pixels = 0;
    double max_strength = 0, max_confidence = 0;
};

Diff compare(const EdgeMap& a, const EdgeMap& b) {
    Diff d;
    for (int y = 0; y < a.labels.height(); ++y)
        for (int x = 0; x < a.labels.width(); ++x) {
            d.edge_pixels += a.labels.at(x, y) != 0;
            d.label_pixels += a.labels.at(x, y) != b.labels.at(x, y);
            d.max_strength = std::max(d.max_strength, double(std::abs(a.strength.at(x, y) - b.strength.at(x, y))));
            d.max_confidence =
                std::max(d.max_confidence, double(std::abs(a.confidence.at(x, y) - b.confidence.at(x, y))));
        }
    return d;
}

EdgeMap reference(Method m, const Rig& rig, const ExtractorParams& p, const Frames& f) {
    std::string err;
    auto ex = make_reference_extractor(m, rig, p, err);
    REQUIRE(ex);
    EdgeMap out;
    REQUIRE(ex->extract(f, out).empty());
    return out;
}

} // namespace

TEST_CASE("fast two-shot and single-shot equal the reference bit for bit") {
    const Rig rig = Rig::regular(8);
    for (const std::string& isa : available_isas()) {
        for (auto [w, h, thin, normalize] :
             {std::tuple{160, 120, true, false}, std::tuple{97, 61, true, false}, std::tuple{333, 250, true, false},
              std::tuple{160, 120, false, false}, std::tuple{161, 117, true, true}}) {
            const ExtractorParams p = hexagon_params(thin, normalize);
            const Pair s = noisy_scene(rig, w, h, 8, static_cast<unsigned>(w));
            Frames f;
            f.m1 = s.m1.view();
            f.m2 = s.m2.view();
            for (Method m : {Method::TwoShot, Method::TwoShotPaper, Method::SingleShot}) {
                const EdgeMap want = reference(m, rig, p, f);
                for (int threads : {1, 2, 3, 8}) { // 8: bands of a few rows, groups across many
                    CAPTURE(isa);
                    CAPTURE(w);
                    CAPTURE(method_name(m));
                    CAPTURE(threads);
                    CAPTURE(thin);
                    CAPTURE(normalize);
                    FastOptions o;
                    o.isa = isa;
                    o.threads = threads;
                    std::string err;
                    auto fast = make_fast_extractor(m, rig, p, o, err);
                    REQUIRE_MESSAGE(fast, err);
                    EdgeMap got;
                    REQUIRE(fast->extract(f, got).empty());
                    REQUIRE(fast->extract(f, got).empty()); // steady state: second frame, same buffers
                    const Diff d = compare(want, got);
                    CHECK(d.edge_pixels > 30);
                    CHECK(d.label_pixels == 0);
                    CHECK(d.max_strength == 0.0);
                    CHECK(d.max_confidence == 0.0);
                }
            }
        }
    }
}

namespace {

/// M1 and M2 of a polygon casting narrow shadows, with Gaussian noise (8-bit codes).
struct NoisyPair {
    Pair s;
    Frames f;
    NoisyPair(const Rig& rig, double shadow_px, int sides, double first_normal_deg, double sigma, unsigned seed) {
        test::SceneSpec sc;
        sc.width = 240;
        sc.height = 180;
        sc.shadow_px = shadow_px;
        sc.ambient = 0.05;
        sc.occluder = test::Polygon::regular({120.3, 90.3}, 60.0, sides, first_normal_deg);
        s = Pair{test::render(sc, rig, 0.0), test::render(sc, rig, 180.0)};
        std::mt19937 rng(seed);
        std::normal_distribution<double> noise(0.0, sigma);
        for (ColorImage* im : {&s.m1, &s.m2})
            for (auto& v : im->pixels) v = static_cast<std::uint8_t>(std::clamp(v + noise(rng), 0.0, 255.0));
        f.m1 = s.m1.view();
        f.m2 = s.m2.view();
    }
};

/// Every ISA at 1, 2, 3 and 8 threads (bands cut differently) gives `want`.
void check_fast_equals(const EdgeMap& want, const Rig& rig, const ExtractorParams& p, const Frames& f, bool confidence) {
    for (const std::string& isa : available_isas()) {
        for (int threads : {1, 2, 3, 8}) {
            CAPTURE(isa);
            CAPTURE(threads);
            FastOptions o;
            o.isa = isa;
            o.threads = threads;
            o.confidence = confidence;
            std::string err;
            auto fast = make_fast_extractor(Method::TwoShot, rig, p, o, err);
            REQUIRE_MESSAGE(fast, err);
            EdgeMap got;
            REQUIRE(fast->extract(f, got).empty());
            const Diff d = compare(want, got);
            CHECK(d.label_pixels == 0);
            CHECK(d.max_strength == 0.0);
        }
    }
}

} // namespace

TEST_CASE("fast two-shot: the chain rule's weak groups are kept as the reference keeps them, across bands") {
    // No seeds at all (high out of reach): every edge pixel kept is kept by
    // the chain rule, which the fast path applies after all bands.
    const Rig rig = Rig::regular(8);
    ExtractorParams p = hexagon_params();
    p.two_shot.hysteresis.high = 100.0f;
    // Narrow shadows (1.5 px): the confidence falls back right beyond them.
    const NoisyPair in(rig, 1.5, 7, 10.0, 2.0, 7);
    const EdgeMap want = reference(Method::TwoShot, rig, p, in.f);
    ExtractorParams off = p;
    off.two_shot.chains.min_pixels = 0;
    const Diff by_rule = compare(want, reference(Method::TwoShot, rig, off, in.f));
    CHECK(by_rule.edge_pixels > 100); // the rule keeps edges
    check_fast_equals(want, rig, p, in.f, false); // the rule reads the confidence all the same
}

TEST_CASE("fast two-shot: seeds reach across gaps along an edge as in the reference, across bands") {
    // Narrow shadows in noise: the edges break into pieces, and the seeds'
    // reach across one-pixel gaps (ChainRule::bridge_px) keeps some of them.
    const Rig rig = Rig::regular(8);
    const ExtractorParams p = hexagon_params();
    REQUIRE(p.two_shot.chains.bridge_px == 2);
    const NoisyPair in(rig, 1.2, 9, 4.0, 3.0, 11);
    const EdgeMap want = reference(Method::TwoShot, rig, p, in.f);
    ExtractorParams off = p;
    off.two_shot.chains.bridge_px = 0;
    const Diff by_reach = compare(want, reference(Method::TwoShot, rig, off, in.f));
    CHECK(by_reach.edge_pixels > 0); // the reach keeps pixels here
    check_fast_equals(want, rig, p, in.f, true);
}

TEST_CASE("fast path on irregular rigs (fractional traversal steps) and BGR input") {
    const ExtractorParams p = hexagon_params();
    for (int n : {2, 3, 5, 12}) {
        Rig rig = Rig::regular(n);
        for (auto& l : rig.leds) l.angle_deg += 7.0; // off the pixel grid's axes
        const Pair s = noisy_scene(rig, 150, 110, 6, static_cast<unsigned>(n));
        // The same pixels in BGR order.
        ColorImage b1 = s.m1, b2 = s.m2;
        for (ColorImage* im : {&b1, &b2})
            for (std::size_t i = 0; i < im->pixels.size(); i += 3) std::swap(im->pixels[i], im->pixels[i + 2]);
        Frames f, fb;
        f.m1 = s.m1.view();
        f.m2 = s.m2.view();
        fb.m1 = {b1.pixels.data(), b1.width, b1.height, b1.width * 3, ChannelOrder::BGR};
        fb.m2 = {b2.pixels.data(), b2.width, b2.height, b2.width * 3, ChannelOrder::BGR};
        for (Method m : {Method::TwoShot, Method::TwoShotPaper})
        for (const std::string& isa : available_isas()) {
            const EdgeMap want = reference(m, rig, p, f);
            CAPTURE(n);
            CAPTURE(isa);
            CAPTURE(method_name(m));
            FastOptions o;
            o.isa = isa;
            o.threads = 2;
            std::string err;
            auto fast = make_fast_extractor(m, rig, p, o, err);
            REQUIRE(fast);
            EdgeMap got;
            REQUIRE(fast->extract(fb, got).empty());
            const Diff d = compare(want, got);
            CHECK(d.edge_pixels > 20);
            // Bilinear NMS weights are computed once per direction here and per
            // pixel in the reference; allow rounding ties at 0.1% of edge pixels.
            CHECK(d.label_pixels <= std::max(1, d.edge_pixels / 1000));
            CHECK(d.max_confidence == 0.0);
        }
    }
}

TEST_CASE("fast path: the 8-LED kernel's variants equal the reference") {
    // Rotated hues (no hue on an axis), a threshold of 0 (the kernel that
    // tests low per direction) and a frame wider than the record strides.
    Rig rotated = Rig::regular(8);
    for (auto& l : rotated.leds) l.hue_deg += 22.5;
    ExtractorParams zero_low = hexagon_params();
    zero_low.two_shot.hysteresis.low = 0.0f;
    zero_low.two_shot_paper.hysteresis.low = 0.0f;
    ExtractorParams no_lines = hexagon_params();
    no_lines.two_shot.line_pooling = false;
    ExtractorParams pale = hexagon_params(); // a ring the camera sees less saturated: thresholds scaled
    pale.two_shot.ring_chroma = 0.5f;
    pale.two_shot_paper.ring_chroma = 0.5f;
    struct Case {
        const char* what;
        Rig rig;
        ExtractorParams params;
        int w, h;
    };
    for (const Case& c : {Case{"rotated hues", rotated, hexagon_params(), 203, 90},
                          Case{"low = 0", Rig::regular(8), zero_low, 130, 70},
                          Case{"line pooling off", Rig::regular(8), no_lines, 150, 60},
                          Case{"ring chroma 0.5", Rig::regular(8), pale, 120, 64},
                          Case{"wider than 4096", Rig::regular(8), hexagon_params(), 4133, 9}}) {
        const Pair s = noisy_scene(c.rig, c.w, c.h, 8, 5);
        Frames f;
        f.m1 = s.m1.view();
        f.m2 = s.m2.view();
        for (Method m : {Method::TwoShot, Method::TwoShotPaper})
        for (const std::string& isa : available_isas()) {
            const EdgeMap want = reference(m, c.rig, c.params, f);
            CAPTURE(c.what);
            CAPTURE(isa);
            CAPTURE(method_name(m));
            FastOptions o;
            o.isa = isa;
            o.threads = 2;
            std::string err;
            auto fast = make_fast_extractor(m, c.rig, c.params, o, err);
            REQUIRE_MESSAGE(fast, err);
            EdgeMap got;
            REQUIRE(fast->extract(f, got).empty());
            const Diff d = compare(want, got);
            CHECK(d.edge_pixels > 20);
            CHECK(d.label_pixels == 0);
            CHECK(d.max_strength == 0.0);
        }
    }
}

TEST_CASE("fast path: tiny and thin images, and frame size changes") {
    const Rig rig = Rig::regular(8);
    const ExtractorParams p = hexagon_params();
    FastOptions o;
    o.threads = 3;
    std::string err;
    for (Method m : {Method::TwoShot, Method::TwoShotPaper}) {
    auto fast = make_fast_extractor(m, rig, p, o, err);
    REQUIRE(fast);
    for (auto [w, h] : {std::pair{3, 3}, std::pair{9, 4}, std::pair{4, 40}, std::pair{64, 48}, std::pair{17, 5}}) {
        CAPTURE(w);
        CAPTURE(h);
        const Pair s = noisy_scene(rig, w, h, 4, 3);
        Frames f;
        f.m1 = s.m1.view();
        f.m2 = s.m2.view();
        EdgeMap got;
        REQUIRE(fast->extract(f, got).empty());
        const Diff d = compare(reference(m, rig, p, f), got);
        CHECK(d.label_pixels == 0);
        CHECK(d.max_confidence == 0.0);
    }
    }
}

TEST_CASE("fast path refuses what it does not implement") {
    std::string err;
    CHECK_FALSE(make_fast_extractor(Method::TwoShotPaper, Rig::regular(8), ExtractorParams{}, {}, err));
    CHECK(err.find("hexagon") != std::string::npos);
    CHECK_FALSE(make_fast_extractor(Method::Conventional, Rig::regular(8), hexagon_params(), {}, err));
    FastOptions o;
    o.isa = "sse9";
    CHECK_FALSE(make_fast_extractor(Method::TwoShot, Rig::regular(8), hexagon_params(), o, err));
    o.isa = "auto";
    o.threads = 0;
    CHECK_FALSE(make_fast_extractor(Method::TwoShot, Rig::regular(8), hexagon_params(), o, err));
    CHECK_FALSE(make_fast_extractor(Method::TwoShot, Rig::regular(64), hexagon_params(), {}, err));
    CHECK(err.find("63 LEDs") != std::string::npos);
    CHECK(make_fast_extractor(Method::TwoShot, Rig::regular(63), hexagon_params(), {}, err));
    auto ok = make_fast_extractor(Method::TwoShot, Rig::regular(8), hexagon_params(), {}, err);
    REQUIRE(ok);
    EdgeMap out;
    Frames f;
    CHECK(ok->extract(f, out).find("missing M1") != std::string::npos);
    MESSAGE("fast path in use: ", ok->implementation());
}

TEST_CASE("reference with hs_plane = hexagon finds what hsv finds on the octagon") {
    const Rig rig = Rig::regular(8);
    test::SceneSpec s;
    s.occluder = test::Polygon::regular({80.3, 60.3}, 30.0, 8, 0.0);
    s.ambient = 0.05;
    const ColorImage m1 = test::render(s, rig, 0.0), m2 = test::render(s, rig, 180.0);
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    const EdgeMap hex = reference(Method::TwoShotPaper, rig, hexagon_params(), f);
    const EdgeMap hsv = reference(Method::TwoShotPaper, rig, ExtractorParams{}, f);
    const Diff d = compare(hsv, hex);
    MESSAGE("hsv edge pixels ", d.edge_pixels, ", label differences with hexagon ", d.label_pixels);
    CHECK(d.edge_pixels > 150);
    // Differences sit at the corners, where hexagon and HSV hues differ most
    // relative to the tolerances; the suite-level F1 comparison is rfcam eval.
    CHECK(d.label_pixels <= d.edge_pixels / 20);
}

TEST_CASE("fast two-shot with correlated noise (PoolingRatios not 1) equals the reference bit for bit") {
    const Rig rig = Rig::regular(8);
    ExtractorParams p = hexagon_params();
    // A bilinear demosaic's ratios (SensorModel::demosaic_pooling_ratios()), one channel each way off.
    p.two_shot.noise.pooling.sharp = {0.435f, 0.579f, 0.41f};
    p.two_shot.noise.pooling.line = {0.529f, 0.688f, 0.55f};
    p.two_shot.noise.pooling.diagonal = {0.426f, 0.498f, 0.47f};
    const NoisyPair in(rig, 1.5, 7, 5.0, 3.0, 11);
    const EdgeMap want = reference(Method::TwoShot, rig, p, in.f);
    // The ratios change what is found: fewer sigmas of noise on the sharp and line estimates.
    const EdgeMap plain = reference(Method::TwoShot, rig, hexagon_params(), in.f);
    int differ = 0;
    for (int y = 0; y < want.confidence.height(); ++y)
        for (int x = 0; x < want.confidence.width(); ++x) differ += want.confidence.at(x, y) != plain.confidence.at(x, y);
    CHECK(differ > 100);
    check_fast_equals(want, rig, p, in.f, true);
}
