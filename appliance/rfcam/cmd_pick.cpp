// SPDX-License-Identifier: MIT
// `rfcam pick`: part poses for bin picking from an (M1, M2) pair, offline.
//
//   rfcam pick --rig R.toml --model PART --m1 M1.png --m2 M2.png --out poses.json [--vis V.png]
//
// PART is a built-in model (flange-shaft, l-bracket, t-bar), or a model file
// (TOML, docs/picking.md); --model may be repeated or comma-separated. The
// edges come from the noise-aware two-shot extractor with the rig file's
// parameters; the poses from directional chamfer matching (rfcam/pose).
#include "commands.hpp"
#include "image_io.hpp"
#include "picking.hpp"
#include "picking_eval.hpp"
#include "rig_file.hpp"
#include "rfcam/pipeline/canny.hpp"
#include "rfcam/pose/matcher.hpp"

#include <chrono>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>

namespace rfcam::cli {

namespace {

struct PickOptions {
    std::string rig, m1, m2, out, vis;
    std::vector<std::string> models;
    double focal_px = 0.0; // 0: the virtual rig's camera of the image size
    bool plain = false;    // plain FDCM: edge orientation only, not the LED side
    double floor_depth_mm = 0.0; // the bin's floor along the optical axis; 0: not known
    bool no_shading = false;
};

int run_pick(const PickOptions& o) {
    auto fail = [](const std::string& msg, int code = kBadInput) {
        std::fprintf(stderr, "rfcam pick: %s\n", msg.c_str());
        return code;
    };
    RigFile rig;
    if (auto err = load_rig_file(o.rig, rig); !err.empty()) return fail(err);
    std::vector<pose::PartModel> models;
    for (const std::string& list : o.models) {
        std::stringstream ss(list);
        std::string name;
        while (std::getline(ss, name, ',')) {
            pose::PartModel m;
            if (auto err = picking::resolve_model(name, "", m); !err.empty()) return fail("--model: " + err);
            models.push_back(m);
        }
    }
    if (models.empty()) return fail("--model: none given");
    ColorImage m1, m2;
    if (auto err = load_color_image(o.m1, m1); !err.empty()) return fail(err);
    if (auto err = load_color_image(o.m2, m2); !err.empty()) return fail(err);
    if (m1.width != m2.width || m1.height != m2.height)
        return fail(o.m2 + ": size differs from " + o.m1);
    pose::Intrinsics cam = pose::Intrinsics::for_size(m1.width, m1.height);
    if (o.focal_px > 0) cam.f = o.focal_px;
    else if (o.focal_px < 0) return fail("--focal-px: must be positive");
    if (o.floor_depth_mm != 0.0 && !(o.floor_depth_mm >= 50.0 && o.floor_depth_mm <= 10000.0))
        return fail("--floor-depth-mm: must be 0 (not known) or 50 to 10000 mm");

    Frames frames;
    frames.m1 = m1.view();
    frames.m2 = m2.view();
    std::string error;
    auto ex = make_extractor(Method::TwoShot, rig.rig, rig.params, error);
    if (!ex) return fail(o.rig + ": " + error);
    EdgeMap edges;
    if (auto err = ex->extract(frames, edges); !err.empty()) return fail(err);

    pose::MatchParams mp;
    mp.ring_radius_mm = rig.radius_mm.value_or(30.0);
    if (o.plain) mp.chamfer.directed = false, mp.chamfer.channels /= 2;
    if (o.floor_depth_mm > 0) mp.use_support = true, mp.support = pose::SupportPlane::at_depth(o.floor_depth_mm);
    if (o.no_shading) mp.shading_margin_px = 0.0;
    pose::Matcher matcher;
    for (const auto& m : models)
        if (auto err = matcher.add_model(m, cam, mp); !err.empty()) return fail("--model: " + err);
    std::vector<pose::Detection> det;
    pose::MatchStats stats;
    const auto t0 = std::chrono::steady_clock::now();
    Plane<std::uint8_t> white;
    pose::white_image(frames.m1, frames.m2, white);
    matcher.set_shading_image(white.view());
    if (auto err = matcher.detect(edges.labels.view(), rig.rig, det, &stats); !err.empty()) return fail(err);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();

    nlohmann::json j;
    j["width"] = m1.width;
    j["height"] = m1.height;
    j["camera"] = {{"focal_px", cam.f}, {"cx", cam.cx}, {"cy", cam.cy}};
    j["matching"] = o.plain ? "plain" : "directed";
    j["matching_ms"] = ms;
    j["image_segments"] = stats.image_segments;
    j["detections"] = nlohmann::json::array();
    for (const auto& d : det) j["detections"].push_back(picking::detection_json<nlohmann::json>(d, cam));
    {
        std::ofstream f(o.out);
        f << j.dump(2) << "\n";
        f.close(); // a full disk shows at the last flush
        if (!f) return fail(o.out + ": cannot write", kFailure);
    }
    if (!o.vis.empty())
        if (auto err = save_color_png(o.vis, eval::draw_detections(m1, det, matcher.models(), cam)); !err.empty())
            return fail(err, kFailure);
    std::fprintf(stderr, "rfcam pick: %zu detections in %.0f ms -> %s\n", det.size(), ms, o.out.c_str());
    return kOk;
}

} // namespace

void register_pick(CLI::App& app, int& exit_code) {
    auto opts = std::make_shared<PickOptions>();
    CLI::App* cmd = app.add_subcommand("pick", "Bin picking: part poses from an (M1, M2) pair by directional chamfer matching");
    cmd->add_option("--rig", opts->rig, "Rig file (LEDs, extractor parameters, radius_mm)")->required();
    cmd->add_option("--model", opts->models,
                    "Part model: flange-shaft, l-bracket, t-bar, or a model file (TOML); repeat or comma-separate for several")
        ->required();
    cmd->add_option("--m1", opts->m1, "M1 image (hues H)")->required();
    cmd->add_option("--m2", opts->m2, "M2 image (hues H + 180)")->required();
    cmd->add_option("--out", opts->out, "poses.json to write")->required();
    cmd->add_option("--vis", opts->vis, "PNG: the detections drawn over M1");
    cmd->add_option("--focal-px", opts->focal_px, "Focal length in pixels (default: the virtual rig's camera, 1.1 * diagonal / 1.25)");
    cmd->add_option("--floor-depth-mm", opts->floor_depth_mm,
                    "Depth of the bin's floor along the optical axis (the camera looking down at it): poses through it are refused");
    cmd->add_flag("--no-shading", opts->no_shading,
                  "Keep the lowest outline cost always, not the pose whose faces' brightness agrees with M1 + M2");
    cmd->add_flag("--plain", opts->plain, "Plain directional chamfer matching (edge orientation only, not the LED side)");
    cmd->callback([opts, &exit_code] { exit_code = run_pick(*opts); });
}

} // namespace rfcam::cli
