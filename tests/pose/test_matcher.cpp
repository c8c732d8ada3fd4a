// SPDX-License-Identifier: MIT
// Models, geometry, and matching: a synthetic template at a known pose, a rendered bin's topmost parts.
#include "rfcam/pose/matcher.hpp"
#include "rfcam/pipeline/fast.hpp"
#include "rfcam/rig/capture.hpp"

#include <algorithm>
#include <cmath>
#include <doctest/doctest.h>

using namespace rfcam;
using namespace rfcam::pose;

namespace {

M3 from_row_major(const std::array<double, 9>& r) {
    M3 m;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m.m[i][j] = r[static_cast<std::size_t>(i * 3 + j)];
    return m;
}

/// The label map a perfect extractor would give for the part alone: its depth edges, labelled by the LED on the normal's side.
Plane<std::uint8_t> synthetic_edges(const PartModel& m, const Pose& pose, const Intrinsics& cam) {
    const Rig ring = Rig::regular(8);
    Plane<std::uint8_t> lab(cam.width, cam.height, 0);
    std::vector<ModelEdgePoint> pts;
    render_model_edges(m, pose, cam, 30.0, pts);
    for (const auto& e : pts)
        lab.at(static_cast<int>(e.x), static_cast<int>(e.y)) = static_cast<std::uint8_t>(1 + ring.nearest_led(angle_of({e.nx, e.ny})));
    return lab;
}

/// A `bin` scene at 640x480 rendered with its M1 and M2 only, and its two-shot edges.
struct RenderedBin {
    sim::CaptureSet cap;
    EdgeMap edges;
    Intrinsics cam;
    explicit RenderedBin(std::uint64_t seed) {
        sim::SimConfig cfg = sim::default_config("bin", seed);
        cfg.scene.width = 640, cfg.scene.height = 480, cfg.scene.size_given = true;
        sim::CaptureOptions co;
        co.flashes = co.white = co.ambient = false;
        REQUIRE(sim::render_capture_set(cfg, cap, co).empty());
        ExtractorParams ep;
        ep.two_shot.noise = NoiseModel::fit(cap.noise);
        std::string err;
        auto ex = make_fast_extractor(Method::TwoShot, cap.ring.rig, ep, FastOptions{}, err);
        REQUIRE(ex);
        REQUIRE(ex->extract(cap.frames(), edges).empty());
        const auto& c = cap.scene.camera;
        cam = Intrinsics{c.width, c.height, c.focal_px, c.cx, c.cy};
    }
    /// Topmost parts (98% visible) with a detection within 10 mm and 10 degrees.
    int topmost_found(const std::vector<Detection>& det, const PartModel& m) const {
        int found = 0;
        for (const auto& p : cap.scene.parts) {
            if (p.visible_fraction < 0.98) continue;
            const V3 t{p.position_mm.x, p.position_mm.y, p.position_mm.z};
            for (const auto& d : det)
                if (norm(d.pose.t - t) < 10 && rotation_error_deg(m, d.pose.R, from_row_major(p.rotation)) < 10) {
                    ++found;
                    break;
                }
        }
        return found;
    }
};

} // namespace

TEST_CASE("roll, pitch, yaw round-trip and rotation errors respect symmetry") {
    const M3 r = from_rpy_deg(12.0, -31.0, 147.0);
    double a, b, c;
    to_rpy_deg(r, a, b, c);
    CHECK(a == doctest::Approx(12.0));
    CHECK(b == doctest::Approx(-31.0));
    CHECK(c == doctest::Approx(147.0));
    CHECK(rotation_angle_deg(r, r * rot_x(0.1)) == doctest::Approx(0.1 * kDegPerRad));
    const PartModel& shaft = *find_builtin_model("flange-shaft");
    // A quarter turn about the shaft is the same shape (square flange); a half turn of the T about its stem too.
    CHECK(rotation_error_deg(shaft, r * rot_z(kPi / 2), r) < 1e-6);
    CHECK(rotation_error_deg(shaft, r * rot_x(kPi / 2), r) == doctest::Approx(90.0));
    CHECK(rotation_error_deg(*find_builtin_model("t-bar"), r * rot_y(kPi), r) < 1e-6);
    CHECK(find_builtin_model("nothing") == nullptr);
    for (const auto& m : builtin_models()) CHECK(m.validate().empty());
    PartModel bad = shaft;
    bad.prims[0].half.x = -1;
    CHECK_FALSE(bad.validate().empty());
}

TEST_CASE("rendered model edges: a box seen face-on has its outline with outward normals") {
    PartModel m;
    m.name = "plate";
    m.prims = {{Primitive::Kind::Box, {0, 0, 0}, M3{}, {20, 10, 2}}};
    m.symmetries = {M3{}};
    const Intrinsics cam = Intrinsics::for_size(320, 240);
    std::vector<ModelEdgePoint> pts;
    const int area = render_model_edges(m, Pose{M3{}, {0, 0, 400}}, cam, 30.0, pts);
    // 40 x 20 mm at 400 mm (front face at 398): f * 40 / 398 by f * 20 / 398 pixels.
    const double wpx = cam.f * 40 / 398, hpx = cam.f * 20 / 398;
    CHECK(area == doctest::Approx(wpx * hpx).epsilon(0.08));
    REQUIRE(!pts.empty());
    for (const auto& e : pts) {
        const double dx = e.x - cam.cx, dy = e.y - cam.cy;
        // The normal points away from the centre.
        CHECK(e.nx * dx + e.ny * dy > 0);
        CHECK(std::abs(e.local.z + 2.0) < 0.01); // on the front face (toward the camera is -z)
    }
}

TEST_CASE("a synthetic part is found at its pose") {
    const Intrinsics cam = Intrinsics::for_size(512, 384);
    for (const char* name : {"flange-shaft", "t-bar"}) {
        CAPTURE(std::string(name));
        const PartModel& m = *find_builtin_model(name);
        Matcher matcher;
        REQUIRE(matcher.add_model(m, cam, MatchParams{}).empty());
        // Off-axis, tilted, at a depth between the templates'.
        Pose truth;
        truth.R = rot_z(0.7) * rot_x(kPi) * rot_y(0.12) * rot_x(-0.1) * m.rest;
        truth.t = {38.0, -21.0, 462.0};
        const auto lab = synthetic_edges(m, truth, cam);
        std::vector<Detection> det;
        REQUIRE(matcher.detect(lab.view(), Rig::regular(8), det).empty());
        REQUIRE(!det.empty());
        const Detection& d = det.front();
        CHECK(d.model == name);
        CHECK(norm(d.pose.t - truth.t) < 2.0);
        CHECK(rotation_error_deg(m, d.pose.R, truth.R) < 2.0);
        CHECK(d.coverage > 0.9);
        CHECK(!d.matched.empty());
        CHECK(det.size() <= 2);
    }
}

TEST_CASE("a flange spun beyond the templates' range is found: the wide first cap and the restarts reach its pose") {
    const Intrinsics cam = Intrinsics::for_size(512, 384);
    const PartModel& m = *find_builtin_model("flange-shaft");
    // The templates span +-26 degrees of spin about the shaft; this one is at 38 (the square's symmetry is 90).
    Pose truth;
    truth.R = rot_z(0.4) * rot_x(kPi) * m.rest * rot_z(38.0 / kDegPerRad);
    truth.t = {-30.0, 18.0, 470.0};
    const auto lab = synthetic_edges(m, truth, cam);
    auto error_of_best = [&](const MatchParams& mp, double& t_err, double& r_err) {
        Matcher matcher;
        REQUIRE(matcher.add_model(m, cam, mp).empty());
        std::vector<Detection> det;
        REQUIRE(matcher.detect(lab.view(), Rig::regular(8), det).empty());
        REQUIRE(!det.empty());
        t_err = norm(det.front().pose.t - truth.t);
        r_err = rotation_error_deg(m, det.front().pose.R, truth.R);
    };
    double t_err = 0, r_err = 0;
    error_of_best(MatchParams{}, t_err, r_err);
    CHECK(t_err < 2.0);
    CHECK(r_err < 2.0);
    // Without them the descent stops in a local minimum of the silhouette (11 degrees off when written).
    MatchParams narrow;
    narrow.refine_first_cap_px = narrow.point_cap_px;
    narrow.restart_deg = 0.0;
    error_of_best(narrow, t_err, r_err);
    CHECK(r_err > 5.0);
}

TEST_CASE("an empty edge map gives no detections, a wrong size is an error") {
    const Intrinsics cam = Intrinsics::for_size(160, 120);
    MatchParams mp;
    mp.depths_mm = {480};
    mp.tilt_steps = 1;
    Matcher matcher;
    REQUIRE(matcher.add_model(*find_builtin_model("l-bracket"), cam, mp).empty());
    Plane<std::uint8_t> empty(160, 120, 0);
    std::vector<Detection> det;
    CHECK(matcher.detect(empty.view(), Rig::regular(8), det).empty());
    CHECK(det.empty());
    Plane<std::uint8_t> other(100, 100, 0);
    CHECK_FALSE(matcher.detect(other.view(), Rig::regular(8), det).empty());
}

TEST_CASE("the bin scene's ground truth: every part's pose reproduces its silhouette") {
    for (const char* scene : {"bin", "bin-mixed"}) {
        CAPTURE(std::string(scene));
        sim::SceneRequest req;
        req.name = scene;
        req.width = 320, req.height = 240;
        req.seed = 3;
        sim::Scene s;
        REQUIRE(sim::make_scene(req, s).empty());
        REQUIRE(s.parts.size() >= 8);
        const Intrinsics cam{s.camera.width, s.camera.height, s.camera.focal_px, s.camera.cx, s.camera.cy};
        int topmost = 0;
        REQUIRE(s.has_support);
        const SupportPlane floor{{s.support_normal.x, s.support_normal.y, s.support_normal.z}, s.support_offset_mm};
        double lowest = -1e9;
        for (const auto& p : s.parts) {
            const PartModel* m = find_builtin_model(p.model);
            REQUIRE(m != nullptr);
            CHECK(p.visible_px <= p.area_px);
            topmost += p.visible_fraction > 0.98;
            std::vector<ModelEdgePoint> pts;
            const int area = render_model_edges(*m, Pose{from_row_major(p.rotation), {p.position_mm.x, p.position_mm.y, p.position_mm.z}}, cam, 30.0, pts);
            CHECK(area == doctest::Approx(p.area_px).epsilon(0.01));
            // No part reaches under the bin's floor by more than its settling into the pile (3 mm).
            const double under = depth_under(*m, Pose{from_row_major(p.rotation), {p.position_mm.x, p.position_mm.y, p.position_mm.z}}, floor);
            CHECK(under <= 3.0 + 1e-6);
            lowest = std::max(lowest, under);
        }
        CHECK(topmost >= 2);
        CHECK(lowest > 0.0); // some part lies on the floor itself
    }
}

TEST_CASE("depth_under: how far a part reaches under the plane it rests on") {
    PartModel box;
    box.name = "box";
    box.prims.push_back({Primitive::Kind::Box, {0, 0, 0}, M3{}, {30, 15, 4}});
    const SupportPlane floor = SupportPlane::at_depth(505.0);
    // Seen from above at 500 mm: its far face at 504 mm, 1 mm above the floor.
    CHECK(depth_under(box, Pose{M3{}, {0, 0, 500}}, floor) == doctest::Approx(-1.0));
    CHECK(depth_under(box, Pose{M3{}, {0, 0, 511}}, floor) == doctest::Approx(10.0));
    // Stood on its end (rotated 90 degrees about x): its 15 mm half side points down.
    CHECK(depth_under(box, Pose{rot_x(kPi / 2), {0, 0, 490}}, floor) == doctest::Approx(0.0).epsilon(1e-9));
    PartModel rod;
    rod.name = "rod";
    rod.prims.push_back({Primitive::Kind::Cylinder, {0, 0, 0}, M3{}, {10, 0, 30}});
    // Lying (axis across the view): the radius reaches down; standing: the half length.
    CHECK(depth_under(rod, Pose{rot_x(kPi / 2), {0, 0, 500}}, floor) == doctest::Approx(5.0));
    CHECK(depth_under(rod, Pose{M3{}, {0, 0, 470}}, floor) == doctest::Approx(-5.0));
    // Tilted 30 degrees: half length sin 30 + radius cos 30 below its centre.
    CHECK(depth_under(rod, Pose{rot_x(kPi / 3), {0, 0, 480}}, floor) ==
          doctest::Approx(480.0 + 30.0 * 0.5 + 10.0 * std::sqrt(3.0) / 2.0 - 505.0));
    // A tilted floor: the plane through (0, 0, 505) whose normal leans 10 degrees toward +y.
    const V3 n = normalized(V3{0, std::sin(10.0 / kDegPerRad) * -1.0, -std::cos(10.0 / kDegPerRad)});
    const SupportPlane tilted{n, dot(n, V3{0, 0, 505})};
    CHECK(depth_under(box, Pose{M3{}, {0, 0, 505}}, tilted) > 0.0);
}

TEST_CASE("rest_on: a part turned through the floor is set back on it along its ray") {
    PartModel box;
    box.name = "box";
    box.prims.push_back({Primitive::Kind::Box, {0, 0, 0}, M3{}, {30, 15, 4}});
    const SupportPlane floor = SupportPlane::at_depth(505.0);
    // Off the axis and tilted 30 degrees about y: an edge 13.5 mm through the floor.
    const Pose through{rot_y(kPi / 6), {40, -25, 500}};
    REQUIRE(depth_under(box, through, floor) > 10.0);
    const Pose set = rest_on(box, through, floor);
    CHECK(depth_under(box, set, floor) == doctest::Approx(0.0).epsilon(1e-9));
    CHECK(set.t.z < through.t.z);
    // Along the ray: the origin's image does not move, the rotation stays.
    CHECK(set.t.x / set.t.z == doctest::Approx(through.t.x / through.t.z));
    CHECK(set.t.y / set.t.z == doctest::Approx(through.t.y / through.t.z));
    CHECK(rotation_error_deg(box, set.R, through.R) == doctest::Approx(0.0));
    // Above the floor, or resting on it: unchanged.
    const Pose above{M3{}, {40, -25, 480}};
    const Pose same = rest_on(box, above, floor);
    CHECK(same.t.z == above.t.z);
    CHECK(same.t.x == above.t.x);
}

TEST_CASE("a rendered bin: the topmost parts are found from the two-shot edges") {
    const RenderedBin bin(4);
    const sim::CaptureSet& cap = bin.cap;
    const EdgeMap& e = bin.edges;
    const Intrinsics& cam = bin.cam;
    Matcher matcher;
    REQUIRE(matcher.add_model(*find_builtin_model("flange-shaft"), cam, MatchParams{}).empty());
    std::vector<Detection> det;
    REQUIRE(matcher.detect(e.labels.view(), cap.ring.rig, det).empty());
    const PartModel& m = *find_builtin_model("flange-shaft");
    int top = 0, found = 0, false_det = 0;
    for (const auto& p : cap.scene.parts) top += p.visible_fraction >= 0.98;
    found = bin.topmost_found(det, m);
    for (const auto& d : det) {
        bool any = false;
        for (const auto& p : cap.scene.parts)
            any = any || norm(d.pose.t - V3{p.position_mm.x, p.position_mm.y, p.position_mm.z}) < 10;
        false_det += !any;
    }
    MESSAGE("topmost " << top << " found " << found << " detections " << det.size() << " false " << false_det);
    REQUIRE(top >= 1);
    CHECK(found * 4 >= top * 3);
    // 2 of 13 on this seed: poses 11 and 23 mm off a topmost part (slid along the shaft). The suite's
    // figure is the judge: `rfcam eval --picking` (20 seeds, 1024x768), two-shot/directed 3 false of 231
    // detections, 0.15 an image (0.10 before the line pooling of the light's chroma; docs/picking.md).
    CHECK(false_det <= 2);
}

TEST_CASE("a rendered bin: edges already explained by a better detection do not make another") {
    // Seed 2 at 640x480: without the claim two more poses are returned, each
    // matched mostly on the outline of a better detection. (Seed 6 was such a
    // bin before the line pooling of the light's chroma moved its edges.)
    const RenderedBin bin(2);
    const sim::CaptureSet& cap = bin.cap;
    const EdgeMap& e = bin.edges;
    const Intrinsics& cam = bin.cam;
    const PartModel& m = *find_builtin_model("flange-shaft");
    auto detect_with = [&](double claim_px) {
        MatchParams mp;
        mp.claim_px = claim_px;
        Matcher matcher;
        REQUIRE(matcher.add_model(m, cam, mp).empty());
        std::vector<Detection> det;
        REQUIRE(matcher.detect(e.labels.view(), cap.ring.rig, det).empty());
        return det;
    };
    const std::vector<Detection> on = detect_with(MatchParams{}.claim_px), off = detect_with(0.0);
    auto same = [](const Detection& a, const Detection& b) { return norm(a.pose.t - b.pose.t) < 1e-9 && a.score == b.score; };
    // The claim only removes, in order.
    CHECK(on.size() < off.size()); // two fewer when written
    std::size_t j = 0;
    for (const Detection& d : on) {
        while (j < off.size() && !same(off[j], d)) ++j;
        CHECK(j < off.size());
    }
    // ... and what it removes is not a topmost part found.
    CHECK(bin.topmost_found(on, m) == bin.topmost_found(off, m));
}

TEST_CASE("raycast gives the surface normal: a box's faces, a cylinder's side and caps") {
    PartModel box;
    box.name = "box";
    box.prims.push_back({Primitive::Kind::Box, {0, 0, 0}, M3{}, {20, 10, 5}});
    double z;
    V3 n;
    // Face-on: the ray meets the face toward the camera (-z), 5 mm before the centre.
    REQUIRE(raycast(box, Pose{M3{}, {0, 0, 500}}, V3{0, 0, 1}, z, &n));
    CHECK(z == doctest::Approx(495.0));
    CHECK(n.z == doctest::Approx(-1.0));
    // Turned 30 degrees about y: the normal turns with it.
    REQUIRE(raycast(box, Pose{rot_y(kPi / 6), {0, 0, 500}}, V3{0, 0, 1}, z, &n));
    CHECK(n.x == doctest::Approx(-0.5));
    CHECK(n.z == doctest::Approx(-std::sqrt(3.0) / 2));
    PartModel rod;
    rod.name = "rod";
    rod.prims.push_back({Primitive::Kind::Cylinder, {0, 0, 0}, M3{}, {10, 0, 30}});
    // Lying across the view (axis along x): the side, its normal toward the ray's origin.
    const Pose lying{rot_y(kPi / 2), {0, 0, 500}};
    REQUIRE(raycast(rod, lying, normalized(V3{0, 6.0 / 500, 1}), z, &n));
    CHECK(n.y == doctest::Approx(0.6).epsilon(0.02)); // hit 6 mm off the axis, toward +y: sin = 0.6
    CHECK(n.z == doctest::Approx(-0.8).epsilon(0.02));
    // Standing (axis along z): the cap.
    REQUIRE(raycast(rod, Pose{M3{}, {0, 0, 500}}, V3{0, 0, 1}, z, &n));
    CHECK(z == doctest::Approx(470.0));
    CHECK(n.z == doctest::Approx(-1.0));
    std::vector<ModelSurfacePoint> sp;
    const Intrinsics cam = Intrinsics::for_size(320, 240);
    const int area = render_model_surface(box, Pose{M3{}, {0, 0, 500}}, cam, sp);
    CHECK(area == static_cast<int>(sp.size()));
    // The face seen squarely: every pixel faces the camera nearly straight (the rays are within 3 degrees).
    int interior = 0;
    for (const auto& p : sp) {
        CHECK(p.facing > 0.998);
        interior += p.interior;
    }
    // A 40 x 20 mm face at 495 mm, f = 1.1 * 400 / 1.25 = 352 px: about 28 x 14 px, 24 x 10 of them 2 px inside.
    CHECK(area == doctest::Approx(28.4 * 14.2).epsilon(0.1));
    CHECK(interior == doctest::Approx(24.4 * 10.2).epsilon(0.15));
}

TEST_CASE("white_image: the mean of M1 and M2's six channel values, or of M1's three") {
    ColorImage m1(2, 1), m2(2, 1);
    const std::uint8_t a[6] = {10, 20, 30, 200, 250, 255}, b[6] = {40, 50, 60, 0, 0, 1};
    std::copy(a, a + 6, m1.pixels.begin());
    std::copy(b, b + 6, m2.pixels.begin());
    Plane<std::uint8_t> w;
    white_image(m1.view(), m2.view(), w);
    CHECK(w.at(0, 0) == 35);  // (10 + 20 + 30 + 40 + 50 + 60) / 6
    CHECK(w.at(1, 0) == 118); // 706 / 6 = 117.7
    white_image(m1.view(), ColorView{}, w);
    CHECK(w.at(0, 0) == 20);
    CHECK(w.at(1, 0) == 235); // 705 / 3
    white_image(ColorView{}, ColorView{}, w);
    CHECK(w.width() == 0);
}

TEST_CASE("a rendered bin: the shading agrees at a part's true pose, not turned 20 degrees about its own axes") {
    const RenderedBin bin(4);
    const sim::CaptureSet& cap = bin.cap;
    const PartModel& m = *find_builtin_model("flange-shaft");
    Matcher matcher;
    REQUIRE(matcher.add_model(m, bin.cam, MatchParams{}).empty());
    CHECK(std::isnan(matcher.shading_agreement(0, Pose{M3{}, {0, 0, 480}}))); // no image
    Plane<std::uint8_t> white;
    white_image(cap.m1.view(), cap.m2.view(), white);
    matcher.set_shading_image(white.view());
    int parts = 0;
    double spin_drop = 0;
    for (const auto& p : cap.scene.parts) {
        if (p.visible_fraction < 0.98) continue;
        ++parts;
        const Pose truth{from_row_major(p.rotation), {p.position_mm.x, p.position_mm.y, p.position_mm.z}};
        const double at_truth = matcher.shading_agreement(0, truth);
        CHECK(at_truth > 0.85);
        for (double deg : {-20.0, 20.0}) {
            // Tilted about the part's x or y: the shaft's shading moves across it.
            CHECK(matcher.shading_agreement(0, Pose{truth.R * rot_x(deg / kDegPerRad), truth.t}) < at_truth - 0.2);
            CHECK(matcher.shading_agreement(0, Pose{truth.R * rot_y(deg / kDegPerRad), truth.t}) < at_truth - 0.2);
            // Spun about the shaft (z): the shaft looks the same, only the flange's faces change.
            spin_drop += at_truth - matcher.shading_agreement(0, Pose{truth.R * rot_z(deg / kDegPerRad), truth.t});
        }
    }
    REQUIRE(parts >= 5);
    CHECK(spin_drop / (2 * parts) > 0.1); // measured 0.17 (14 parts)
    // M1 alone (what rfcamd has): the same shading, with more noise.
    Plane<std::uint8_t> m1_only;
    white_image(cap.m1.view(), ColorView{}, m1_only);
    Matcher m1_matcher;
    REQUIRE(m1_matcher.add_model(m, bin.cam, MatchParams{}).empty());
    m1_matcher.set_shading_image(m1_only.view());
    for (const auto& p : cap.scene.parts) {
        if (p.visible_fraction < 0.98) continue;
        const Pose truth{from_row_major(p.rotation), {p.position_mm.x, p.position_mm.y, p.position_mm.z}};
        const double both = matcher.shading_agreement(0, truth), alone = m1_matcher.shading_agreement(0, truth);
        CHECK(alone > 0.8);
        CHECK(alone == doctest::Approx(both).epsilon(0.05));
        CHECK(m1_matcher.shading_agreement(0, Pose{truth.R * rot_x(20.0 / kDegPerRad), truth.t}) < alone - 0.2);
    }
}
