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
#include <toml++/toml.h>

namespace rfcam::cli {

namespace {

struct PickOptions {
    std::string rig, m1, m2, out, vis;
    std::vector<std::string> models;
    double focal_px = 0.0; // 0: the virtual rig's camera of the image size
    bool plain = false;    // plain FDCM: edge orientation only, not the LED side
};

bool read_vec3(const toml::node_view<const toml::node>& n, pose::V3& out) {
    const toml::array* a = n.as_array();
    if (!a || a->size() != 3) return false;
    double v[3];
    for (std::size_t i = 0; i < 3; ++i) {
        const auto x = (*a)[i].value<double>();
        if (!x || !std::isfinite(*x)) return false;
        v[i] = *x;
    }
    out = {v[0], v[1], v[2]};
    return true;
}

/// A model file: name, optional rest/tilts/symmetry, [[box]] and [[cylinder]] tables.
std::string load_model_file(const std::string& path, pose::PartModel& m) {
    toml::table t;
    try {
        t = toml::parse_file(path);
    } catch (const toml::parse_error& e) {
        std::ostringstream os;
        os << path << ": " << e.description() << " (line " << e.source().begin.line << ")";
        return os.str();
    }
    const toml::table& ct = t;
    for (auto&& [k, v] : ct) {
        const std::string key(k.str());
        if (key != "name" && key != "rest_rpy_deg" && key != "tilt_a_deg" && key != "tilt_b_deg" && key != "symmetry_z" &&
            key != "box" && key != "cylinder")
            return path + ": unknown key '" + key + "'";
        (void)v;
    }
    m = {};
    m.name = ct["name"].value_or(std::string{});
    if (m.name.empty()) return path + ": name: missing";
    m.tilt_a_deg = ct["tilt_a_deg"].value_or(20.0);
    m.tilt_b_deg = ct["tilt_b_deg"].value_or(20.0);
    pose::V3 rpy;
    if (ct.contains("rest_rpy_deg")) {
        if (!read_vec3(ct["rest_rpy_deg"], rpy)) return path + ": rest_rpy_deg: expected [roll, pitch, yaw]";
        m.rest = pose::from_rpy_deg(rpy.x, rpy.y, rpy.z);
    }
    const auto sym = ct["symmetry_z"].value_or(std::int64_t{1});
    if (sym < 1 || sym > 360) return path + ": symmetry_z: expected 1..360";
    for (std::int64_t k = 0; k < sym; ++k) m.symmetries.push_back(pose::rot_z(2 * pose::kPi * double(k) / double(sym)));
    for (const char* kind : {"box", "cylinder"}) {
        if (!ct.contains(kind)) continue;
        const toml::array* arr = ct[kind].as_array();
        if (!arr) return path + ": " + kind + ": expected [[" + kind + "]] tables";
        for (const auto& node : *arr) {
            const toml::table* pt = node.as_table();
            if (!pt) return path + ": " + kind + ": expected tables";
            pose::Primitive p;
            p.kind = std::string(kind) == "box" ? pose::Primitive::Kind::Box : pose::Primitive::Kind::Cylinder;
            const toml::node_view<const toml::node> v{pt};
            if (!read_vec3(v["center"], p.center)) return path + ": " + kind + ".center: expected [x, y, z] (mm)";
            if (pt->contains("rpy_deg")) {
                if (!read_vec3(v["rpy_deg"], rpy)) return path + ": " + kind + ".rpy_deg: expected [roll, pitch, yaw]";
                p.rot = pose::from_rpy_deg(rpy.x, rpy.y, rpy.z);
            }
            if (p.kind == pose::Primitive::Kind::Box) {
                if (!read_vec3(v["half"], p.half)) return path + ": box.half: expected [hx, hy, hz] (mm)";
            } else {
                p.half.x = v["radius"].value_or(0.0);
                p.half.z = v["half_length"].value_or(0.0);
            }
            m.prims.push_back(p);
        }
    }
    if (auto err = m.validate(); !err.empty()) return path + ": " + err;
    return {};
}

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
            if (const pose::PartModel* m = pose::find_builtin_model(name)) {
                models.push_back(*m);
                continue;
            }
            if (name.find('/') == std::string::npos && name.find(".toml") == std::string::npos) {
                std::string names;
                for (const auto& b : pose::builtin_models()) names += (names.empty() ? "" : ", ") + b.name;
                return fail("--model: unknown model '" + name + "' (" + names + ", or a model file)");
            }
            pose::PartModel m;
            if (auto err = load_model_file(name, m); !err.empty()) return fail("--model: " + err);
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
    pose::Matcher matcher;
    for (const auto& m : models)
        if (auto err = matcher.add_model(m, cam, mp); !err.empty()) return fail("--model: " + err);
    std::vector<pose::Detection> det;
    pose::MatchStats stats;
    const auto t0 = std::chrono::steady_clock::now();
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
    for (const auto& d : det) {
        nlohmann::json segs = nlohmann::json::array();
        for (const auto& s : d.matched) segs.push_back({s.x0, s.y0, s.x1, s.y1});
        nlohmann::json R = nlohmann::json::array();
        for (const auto& row : d.pose.R.m) R.push_back({row[0], row[1], row[2]});
        j["detections"].push_back({{"model", d.model},
                                   {"x_mm", d.x_mm},
                                   {"y_mm", d.y_mm},
                                   {"z_mm", d.z_mm},
                                   {"roll_deg", d.roll_deg},
                                   {"pitch_deg", d.pitch_deg},
                                   {"yaw_deg", d.yaw_deg},
                                   {"rotation", R},
                                   {"score", d.score},
                                   {"cost_px", d.cost_px},
                                   {"coverage", d.coverage},
                                   {"matched_segments", segs}});
    }
    {
        std::ofstream f(o.out);
        f << j.dump(2) << "\n";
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
    cmd->add_flag("--plain", opts->plain, "Plain directional chamfer matching (edge orientation only, not the LED side)");
    cmd->callback([opts, &exit_code] { exit_code = run_pick(*opts); });
}

} // namespace rfcam::cli
