// SPDX-License-Identifier: MIT
// Part models by name for `rfcam pick` and rfcamd's [picking]: built-in ones and model files.
#include "picking.hpp"

#include "read_file.hpp"
#include "toml_text.hpp"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdint>
#include <toml++/toml.h>

namespace rfcam::picking {

namespace {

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

/// A number key: absent leaves `out`; present, it must be a finite number.
bool read_number(const toml::node_view<const toml::node>& n, double& out) {
    if (!n) return true;
    if (const auto* i = n.as_integer()) return out = static_cast<double>(i->get()), true;
    if (const auto* f = n.as_floating_point(); f && std::isfinite(f->get())) return out = f->get(), true;
    return false;
}

} // namespace

std::string builtin_model_names() {
    std::string names;
    for (const auto& b : pose::builtin_models()) names += (names.empty() ? "" : ", ") + b.name;
    return names;
}

bool is_model_file(const std::string& name) {
    return name.find('/') != std::string::npos || name.find(".toml") != std::string::npos;
}

std::string load_model_file(const std::string& path, pose::PartModel& m) {
    std::string text;
    if (auto e = read_file_at_most(path, kMaxModelFileBytes, "a model file", text); !e.empty()) return printable(e);
    return parse_model_toml(text, path, m);
}

namespace {

std::string parse_model(std::string_view text, const std::string& path, pose::PartModel& m) {
    toml::table t;
    if (auto e = parse_toml_text(text, path, t); !e.empty()) return e;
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
    // A name is how `--model`, POSES and the logs refer to the part: an identifier.
    const bool word = m.name.size() <= 64 && std::all_of(m.name.begin(), m.name.end(), [](unsigned char c) {
        return std::isalnum(c) || c == '-' || c == '_' || c == '.';
    });
    if (!word) return path + ": name: expected 1..64 letters, digits, '-', '_' or '.'";
    m.tilt_a_deg = m.tilt_b_deg = 20.0;
    for (auto [key, out] : {std::pair{"tilt_a_deg", &m.tilt_a_deg}, std::pair{"tilt_b_deg", &m.tilt_b_deg}})
        if (!read_number(ct[key], *out)) return path + ": " + key + ": expected a number (degrees)";
    pose::V3 rpy;
    if (ct.contains("rest_rpy_deg")) {
        if (!read_vec3(ct["rest_rpy_deg"], rpy)) return path + ": rest_rpy_deg: expected [roll, pitch, yaw]";
        m.rest = pose::from_rpy_deg(rpy.x, rpy.y, rpy.z);
    }
    std::int64_t sym = 1;
    if (ct.contains("symmetry_z")) {
        const auto* i = ct["symmetry_z"].as_integer(); // not value<int64_t>(): it converts floats (UB out of range)
        if (!i) return path + ": symmetry_z: expected an integer 1..360";
        sym = i->get();
    }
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
                if (!read_number(v["radius"], p.half.x)) return path + ": cylinder.radius: expected a number (mm)";
                if (!read_number(v["half_length"], p.half.z))
                    return path + ": cylinder.half_length: expected a number (mm)";
            }
            m.prims.push_back(p);
        }
    }
    if (auto err = m.validate(); !err.empty()) return path + ": " + err;
    return {};
}

} // namespace

std::string parse_model_toml(std::string_view text, const std::string& path, pose::PartModel& m) {
    // Names, keys and the parser's quotes of the text may hold any byte: escaped, one printable line.
    std::string err = parse_model(text, path, m);
    return err.empty() ? err : printable(err);
}

std::string resolve_model(const std::string& name, const std::string& base_dir, pose::PartModel& out) {
    if (const pose::PartModel* m = pose::find_builtin_model(name)) {
        out = *m;
        return {};
    }
    if (!is_model_file(name)) return "unknown model '" + name + "' (" + builtin_model_names() + ", or a model file)";
    const std::string path = name[0] == '/' || base_dir.empty() ? name : base_dir + "/" + name;
    return load_model_file(path, out);
}

} // namespace rfcam::picking
