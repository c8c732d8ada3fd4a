// SPDX-License-Identifier: MIT
// Scenes: every catalog scene builds, seeds reproduce, sizes are checked, scene.toml round-trips,
// the stress scenes (dark, black, poster, plastic) have what they are for.
#include "rfcam/rig/capture.hpp"
#include "rfcam/rig/ground_truth.hpp"
#include "rfcam/rig/scene.hpp"

#include <algorithm>
#include <cstdint>
#include <doctest/doctest.h>
#include <string>

using namespace rfcam;
using namespace rfcam::sim;

TEST_CASE("every procedural scene builds at 160x120 and has depth edges") {
    for (const SceneInfo& info : scene_catalog()) {
        if (info.from_files) continue;
        CAPTURE(std::string(info.name));
        SceneRequest req;
        req.name = std::string(info.name);
        // Shadows scale with resolution: at 64x48 most are under a pixel.
        req.width = 160;
        req.height = 120;
        Scene s;
        REQUIRE(make_scene(req, s).empty());
        CHECK(s.validate().empty());
        CHECK(s.width() == 160);
        GroundTruth gt;
        REQUIRE(compute_ground_truth(s, RingModel::regular(8), gt).empty());
        int edges = 0;
        for (int y = 0; y < 120; ++y)
            for (int x = 0; x < 160; ++x) edges += gt.edges.at(x, y) != 0;
        // The calibration card is flat and white on purpose.
        if (info.name == "card")
            CHECK(edges == 0);
        else
            CHECK(edges > 0);
    }
}

TEST_CASE("a scene is a pure function of name, seed and size") {
    SceneRequest req;
    req.name = "bin";
    req.width = 160;
    req.height = 120;
    Scene a, b, c;
    REQUIRE(make_scene(req, a).empty());
    REQUIRE(make_scene(req, b).empty());
    req.seed = 2;
    REQUIRE(make_scene(req, c).empty());
    auto same = [](const Plane<float>& p, const Plane<float>& q) {
        return std::equal(p.data(), p.data() + p.width() * p.height(), q.data());
    };
    CHECK(same(a.depth_mm, b.depth_mm));
    CHECK(same(a.albedo[1], b.albedo[1]));
    CHECK_FALSE(same(a.depth_mm, c.depth_mm));
}

TEST_CASE("whole captures reproduce bit for bit from the seed") {
    SimConfig cfg = default_config("bin", 7);
    cfg.scene.width = 96, cfg.scene.height = 72;
    CaptureSet a, b;
    REQUIRE(render_capture_set(cfg, a).empty());
    REQUIRE(render_capture_set(cfg, b).empty());
    CHECK(a.m1.pixels == b.m1.pixels);
    CHECK(a.m2.pixels == b.m2.pixels);
    CHECK(a.flashes.size() == 8);
    CHECK(a.m1.pixels != a.m2.pixels);
    const Frames f = a.frames();
    CHECK(f.flashes.size() == 8);
    CHECK_FALSE(f.white.empty());
}

TEST_CASE("sizes are checked") {
    CHECK_FALSE(check_size(0, 0).empty());
    CHECK_FALSE(check_size(100000, 5).empty());
    CHECK_FALSE(check_size(4096, 4096).empty()); // 16.8 megapixels
    CHECK(check_size(64, 48).empty());
    CHECK(check_size(1280, 960).empty());
    SceneRequest req;
    req.name = "nonsense";
    Scene s;
    CHECK(make_scene(req, s).find("unknown scene") != std::string::npos);
}

TEST_CASE("scene.toml round-trips every parameter") {
    SimConfig c = default_config("print", 42, 6);
    c.scene.width = 320, c.scene.height = 200, c.scene.size_given = true;
    c.ring.radius_mm = 22.5;
    c.led_spread = 0.07;
    c.light.ambient_per_ms = {0.001, 0.002, 0.0031};
    c.sensor.gamma = 2.2;
    c.sensor.read_noise_e = 3.25;
    c.sensor.noise = false;
    const std::string text = config_to_toml(c, nullptr);
    SimConfig r;
    REQUIRE(parse_config_toml(text, "scene.toml", r).empty());
    CHECK(r.scene.name == "print");
    CHECK(r.scene.seed == 42);
    CHECK(r.scene.width == 320);
    CHECK(r.scene.size_given);
    CHECK(r.ring.rig.size() == 6);
    CHECK(r.ring.rig.leds[1].angle_deg == 60.0);
    CHECK(r.ring.radius_mm == 22.5);
    CHECK(r.led_spread == 0.07);
    CHECK(r.light.ambient_per_ms[2] == 0.0031);
    CHECK(r.sensor.gamma == 2.2);
    CHECK(r.sensor.read_noise_e == 3.25);
    CHECK_FALSE(r.sensor.noise);
    CHECK(r.rig_name == "rainbow-6");
    // Explicit LED responses survive too.
    c.led_spread = 0.0;
    c.ring.randomize_response(0.1, 3);
    REQUIRE(parse_config_toml(config_to_toml(c, nullptr), "s", r).empty());
    REQUIRE(r.ring.response.size() == 6);
    CHECK(r.ring.response[4].crosstalk[1][2] == c.ring.response[4].crosstalk[1][2]);
    // Unknown keys are errors naming the key.
    const std::string err = parse_config_toml("[sensor]\nexposure = 3.0\n", "x.toml", r);
    CHECK(err.find("x.toml") != std::string::npos);
    CHECK(err.find("sensor.exposure") != std::string::npos);
}

TEST_CASE("Middlebury scenes load from files when the data is present") {
    if (found_data_dir().empty()) {
        MESSAGE("Middlebury data not found; skipped");
        return;
    }
    SceneRequest req;
    req.name = "cones";
    Scene s;
    REQUIRE(make_scene(req, s).empty());
    CHECK(s.width() == 450);
    CHECK(s.height() == 375);
    CHECK(s.validate().empty());
    req.name = "teddy";
    req.size_given = true, req.width = 225, req.height = 188;
    REQUIRE(make_scene(req, s).empty());
    CHECK(s.width() == 225);
}

namespace {

/// Builds a scene at 320x240 twice and checks the two are identical.
Scene build_twice(const char* name, std::uint64_t seed) {
    SceneRequest req;
    req.name = name;
    req.seed = seed;
    req.width = 320;
    req.height = 240;
    Scene a, b;
    REQUIRE(make_scene(req, a).empty());
    REQUIRE(make_scene(req, b).empty());
    CHECK(a.validate().empty());
    auto same = [](const Plane<float>& p, const Plane<float>& q) {
        return p.width() == q.width() && p.height() == q.height() &&
               std::equal(p.data(), p.data() + p.width() * p.height(), q.data());
    };
    CHECK(same(a.depth_mm, b.depth_mm));
    for (int c = 0; c < 3; ++c) CHECK(same(a.albedo[c], b.albedo[c]));
    return a;
}

/// The fraction of pixels whose albedo (max channel, min channel) passes `pred`.
template <class Pred> double albedo_fraction(const Scene& s, Pred pred) {
    int n = 0;
    for (int y = 0; y < s.height(); ++y)
        for (int x = 0; x < s.width(); ++x) {
            const float r = s.albedo[0].at(x, y), g = s.albedo[1].at(x, y), b = s.albedo[2].at(x, y);
            n += pred(std::max({r, g, b}), std::min({r, g, b})) ? 1 : 0;
        }
    return double(n) / (double(s.width()) * s.height());
}

bool saturated(float mx, float mn) { return mx > 4.0f * mn; }

} // namespace

TEST_CASE("scene dark: black velvet covers most of the view") {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        CAPTURE(seed);
        const Scene s = build_twice("dark", seed);
        CHECK(albedo_fraction(s, [](float mx, float) { return mx < 0.05f; }) >= 0.4);
        // The objects are mostly gray (0.3-0.7), not all dark.
        CHECK(albedo_fraction(s, [](float mx, float) { return mx > 0.25f; }) >= 0.03);
    }
}

TEST_CASE("scene black: black objects nearer than the gray table and wall") {
    for (std::uint64_t seed : {1u, 2u, 3u}) {
        CAPTURE(seed);
        const Scene s = build_twice("black", seed);
        GroundTruth gt;
        REQUIRE(compute_ground_truth(s, RingModel::regular(8), gt).empty());
        // Edge pixels are on the near side of a depth step: dark ones are objects.
        int dark_edges = 0;
        for (int y = 0; y < s.height(); ++y)
            for (int x = 0; x < s.width(); ++x) {
                const float mx = std::max({s.albedo[0].at(x, y), s.albedo[1].at(x, y), s.albedo[2].at(x, y)});
                dark_edges += gt.edges.at(x, y) != 0 && mx < 0.12f;
            }
        CHECK(dark_edges >= 50);
        CHECK(albedo_fraction(s, [](float mx, float) { return mx < 0.12f; }) >= 0.02);
        // The table and the wall are mid-gray and light.
        CHECK(albedo_fraction(s, [](float mx, float) { return mx > 0.3f; }) >= 0.5);
    }
}

TEST_CASE("scenes poster and plastic: mostly saturated albedo") {
    for (const char* name : {"poster", "plastic"})
        for (std::uint64_t seed : {1u, 2u, 3u}) {
            CAPTURE(std::string(name));
            CAPTURE(seed);
            const Scene s = build_twice(name, seed);
            CHECK(albedo_fraction(s, saturated) >= 0.3);
        }
}

TEST_CASE("scene plastic: semi-glossy parts") {
    const Scene s = build_twice("plastic", 1);
    REQUIRE(s.has_specular());
    float ks_max = 0.0f;
    for (int y = 0; y < s.height(); ++y)
        for (int x = 0; x < s.width(); ++x) ks_max = std::max(ks_max, s.specular.at(x, y));
    CHECK(ks_max >= 0.05f);
    CHECK(ks_max <= 0.15f);
}
