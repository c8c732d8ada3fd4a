// SPDX-License-Identifier: MIT
// Rig file parsing and writing with toml++, with errors that name file and key.
#include "rig_file.hpp"

#include "toml_text.hpp"

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <toml++/toml.h>

namespace rfcam {

namespace {

struct ParseError {
    std::string message;
};

std::string where(const toml::node& n) {
    const auto& s = n.source();
    return "line " + std::to_string(s.begin.line);
}

double get_number(const toml::node& n, const std::string& key) {
    if (auto v = n.value<double>()) {
        if (!std::isfinite(*v)) throw ParseError{key + ": must be a finite number (" + where(n) + ")"};
        return *v;
    }
    throw ParseError{key + ": expected a number (" + where(n) + ")"};
}

double get_range(const toml::node& n, const std::string& key, double lo, double hi) {
    const double v = get_number(n, key);
    if (v < lo || v > hi) {
        std::ostringstream os;
        os << key << ": " << v << " is out of range [" << lo << ", " << hi << "] (" << where(n) << ")";
        throw ParseError{os.str()};
    }
    return v;
}

int get_int(const toml::node& n, const std::string& key, int lo, int hi) {
    auto v = n.value_exact<std::int64_t>();
    if (!v) throw ParseError{key + ": expected an integer (" + where(n) + ")"};
    if (*v < lo || *v > hi)
        throw ParseError{key + ": " + std::to_string(*v) + " is out of range [" + std::to_string(lo) +
                         ", " + std::to_string(hi) + "] (" + where(n) + ")"};
    return static_cast<int>(*v);
}

const toml::table& as_table(const toml::node& n, const std::string& key) {
    if (const auto* t = n.as_table()) return *t;
    throw ParseError{key + ": expected a table (" + where(n) + ")"};
}

using Setter = std::function<void(const toml::node&, const std::string&)>;

void apply_table(const toml::table& t, const std::string& prefix,
                 const std::map<std::string, Setter>& setters) {
    for (const auto& [k, v] : t) {
        const std::string key = prefix + std::string(k.str());
        auto it = setters.find(std::string(k.str()));
        if (it == setters.end()) throw ParseError{"unknown key '" + key + "' (" + where(v) + ")"};
        it->second(v, key);
    }
}

Setter hysteresis_low(Hysteresis& h) {
    return [&h](const toml::node& n, const std::string& k) {
        h.low = static_cast<float>(get_range(n, k, 0.0, 1e6));
    };
}
Setter hysteresis_high(Hysteresis& h) {
    return [&h](const toml::node& n, const std::string& k) {
        h.high = static_cast<float>(get_range(n, k, 0.0, 1e6));
    };
}
Setter hue_tolerance(double& d) {
    return [&d](const toml::node& n, const std::string& k) { d = get_range(n, k, 0.0, 180.0); };
}
Setter hs_plane(HsPlane& m) {
    return [&m](const toml::node& n, const std::string& k) {
        const auto v = n.value<std::string>();
        if (v && *v == "hsv") return void(m = HsPlane::Hsv);
        if (v && *v == "hexagon") return void(m = HsPlane::Hexagon);
        throw ParseError{k + ": expected \"hsv\" or \"hexagon\" (" + where(n) + ")"};
    };
}

const char* hs_plane_name(HsPlane m) { return m == HsPlane::Hexagon ? "hexagon" : "hsv"; }

Setter k_pixels(int& d) {
    return [&d](const toml::node& n, const std::string& k) { d = get_int(n, k, 1, 64); };
}

void check_hysteresis(const Hysteresis& h, const std::string& table) {
    if (h.low > h.high) {
        std::ostringstream os;
        os << table << ": low (" << h.low << ") must not exceed high (" << h.high << ")";
        throw ParseError{os.str()};
    }
}

void parse_extractor(const toml::table& t, ExtractorParams& p) {
    const std::string pre = "extractor.";
    auto dark_floor = [](float& f) -> Setter {
        return [&f](const toml::node& n, const std::string& k) { f = static_cast<float>(get_range(n, k, 1.0, 255.0)); };
    };
    apply_table(t, pre, {
        {"thin", [&](const toml::node& n, const std::string& k) {
             const auto v = n.value<bool>();
             if (!v || !n.is_boolean()) throw ParseError{k + ": expected true or false (" + where(n) + ")"};
             p.thin = *v;
         }},
        {"single_shot", [&](const toml::node& n, const std::string& k) {
             auto& s = p.single_shot;
             apply_table(as_table(n, k), k + ".",
                         {{"k", k_pixels(s.k)},
                          {"hs_plane", hs_plane(s.hs_plane)},
                          {"dark_floor", dark_floor(s.dark_floor)},
                          {"min_saturation", [&](const toml::node& m, const std::string& kk) {
                               s.min_saturation = static_cast<float>(get_range(m, kk, 0.0, 1.0));
                           }},
                          {"hue_tolerance_deg", hue_tolerance(s.hue_tolerance_deg)},
                          {"low", hysteresis_low(s.hysteresis)},
                          {"high", hysteresis_high(s.hysteresis)}});
             check_hysteresis(s.hysteresis, k);
         }},
        {"two_shot", [&](const toml::node& n, const std::string& k) {
             auto& s = p.two_shot;
             apply_table(as_table(n, k), k + ".",
                         {{"k", k_pixels(s.k)},
                          {"normalize", [&](const toml::node& m, const std::string& kk) {
                               if (!m.is_boolean()) throw ParseError{kk + ": expected true or false (" + where(m) + ")"};
                               s.normalize = *m.value<bool>();
                           }},
                          {"hs_plane", hs_plane(s.hs_plane)},
                          {"dark_floor", dark_floor(s.dark_floor)},
                          {"hue_tolerance_deg", hue_tolerance(s.hue_tolerance_deg)},
                          {"low", hysteresis_low(s.hysteresis)},
                          {"high", hysteresis_high(s.hysteresis)}});
             check_hysteresis(s.hysteresis, k);
         }},
        {"conventional", [&](const toml::node& n, const std::string& k) {
             auto& s = p.conventional;
             apply_table(as_table(n, k), k + ".",
                         {{"low", hysteresis_low(s.hysteresis)},
                          {"high", hysteresis_high(s.hysteresis)}});
             check_hysteresis(s.hysteresis, k);
         }},
        {"feris", [&](const toml::node& n, const std::string& k) {
             auto& s = p.feris;
             apply_table(as_table(n, k), k + ".",
                         {{"k", k_pixels(s.k)},
                          {"hue_tolerance_deg", hue_tolerance(s.hue_tolerance_deg)},
                          {"low", hysteresis_low(s.hysteresis)},
                          {"high", hysteresis_high(s.hysteresis)}});
             check_hysteresis(s.hysteresis, k);
         }},
        {"canny", [&](const toml::node& n, const std::string& k) {
             auto& s = p.canny;
             apply_table(as_table(n, k), k + ".",
                         {{"low", [&](const toml::node& m, const std::string& kk) {
                               s.low = get_range(m, kk, 0.0, 10000.0);
                           }},
                          {"high", [&](const toml::node& m, const std::string& kk) {
                               s.high = get_range(m, kk, 0.0, 10000.0);
                           }},
                          {"aperture", [&](const toml::node& m, const std::string& kk) {
                               s.aperture = get_int(m, kk, 3, 7);
                               if (s.aperture % 2 == 0)
                                   throw ParseError{kk + ": must be 3, 5 or 7 (" + where(m) + ")"};
                           }}});
             if (s.low > s.high) throw ParseError{k + ": low must not exceed high"};
         }},
    });
}

} // namespace

std::string parse_rig_toml(std::string_view text, const std::string& source_name, RigFile& out) {
    RigFile r;
    toml::table root;
    if (auto err = parse_toml_text(text, source_name, root); !err.empty()) return err;
    try {
        bool have_leds = false;
        apply_table(root, "", {
            {"name", [&](const toml::node& n, const std::string& k) {
                 auto v = n.value<std::string>();
                 if (!v) throw ParseError{k + ": expected a string (" + where(n) + ")"};
                 r.name = *v;
             }},
            {"radius_mm", [&](const toml::node& n, const std::string& k) {
                 r.radius_mm = get_range(n, k, 1e-3, 1e4);
             }},
            {"led", [&](const toml::node& n, const std::string& k) {
                 const auto* arr = n.as_array();
                 if (!arr || !arr->is_array_of_tables())
                     throw ParseError{k + ": expected [[led]] tables (" + where(n) + ")"};
                 have_leds = true;
                 int i = 0;
                 for (const auto& e : *arr) {
                     const std::string pre = "led[" + std::to_string(i++) + "].";
                     Led led;
                     bool angle = false, hue = false;
                     apply_table(*e.as_table(), pre, {
                         {"angle_deg", [&](const toml::node& m, const std::string& kk) {
                              led.angle_deg = get_range(m, kk, -3600.0, 3600.0);
                              angle = true;
                          }},
                         {"hue_deg", [&](const toml::node& m, const std::string& kk) {
                              led.hue_deg = get_range(m, kk, -3600.0, 3600.0);
                              hue = true;
                          }},
                         {"name", [&](const toml::node& m, const std::string& kk) {
                              if (!m.is_string()) throw ParseError{kk + ": expected a string"};
                          }},
                     });
                     if (!angle) throw ParseError{pre + "angle_deg: missing (" + where(e) + ")"};
                     if (!hue) throw ParseError{pre + "hue_deg: missing (" + where(e) + ")"};
                     r.rig.leds.push_back(led);
                 }
             }},
            {"extractor", [&](const toml::node& n, const std::string& k) {
                 parse_extractor(as_table(n, k), r.params);
             }},
        });
        if (!have_leds) throw ParseError{"no [[led]] tables: a rig needs at least 2 LEDs"};
        if (auto err = r.rig.validate(); !err.empty()) throw ParseError{err};
    } catch (const ParseError& e) {
        return source_name + ": " + e.message;
    }
    out = std::move(r);
    return {};
}

std::string load_rig_file(const std::string& path, RigFile& out) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return path + ": cannot open rig file";
    std::ostringstream ss;
    ss << in.rdbuf();
    if (in.bad()) return path + ": read error";
    return parse_rig_toml(ss.str(), path, out);
}

std::string rig_to_toml(const RigFile& r, bool with_params) {
    std::ostringstream os;
    os.precision(10);
    os << "# rfcam rig file: LED ring geometry (angles in image axes, x right, y down)\n";
    if (!r.name.empty()) os << "name = " << toml::value<std::string>(r.name) << "\n";
    if (r.radius_mm) os << "radius_mm = " << *r.radius_mm << "\n";
    for (const Led& l : r.rig.leds)
        os << "\n[[led]]\nangle_deg = " << l.angle_deg << "\nhue_deg = " << l.hue_deg << "\n";
    if (with_params) {
        const ExtractorParams& p = r.params;
        auto hyst = [&](const Hysteresis& h) { os << "low = " << h.low << "\nhigh = " << h.high << "\n"; };
        os << "\n[extractor]\nthin = " << (p.thin ? "true" : "false") << "\n";
        os << "\n[extractor.single_shot]\nhs_plane = \"" << hs_plane_name(p.single_shot.hs_plane)
           << "\"\ndark_floor = " << p.single_shot.dark_floor << "\nk = " << p.single_shot.k
           << "\nmin_saturation = " << p.single_shot.min_saturation
           << "\nhue_tolerance_deg = " << p.single_shot.hue_tolerance_deg << "\n";
        hyst(p.single_shot.hysteresis);
        os << "\n[extractor.two_shot]\nhs_plane = \"" << hs_plane_name(p.two_shot.hs_plane)
           << "\"\nnormalize = " << (p.two_shot.normalize ? "true" : "false")
           << "\ndark_floor = " << p.two_shot.dark_floor << "\nk = " << p.two_shot.k
           << "\nhue_tolerance_deg = " << p.two_shot.hue_tolerance_deg << "\n";
        hyst(p.two_shot.hysteresis);
        os << "\n[extractor.conventional]\n";
        hyst(p.conventional.hysteresis);
        os << "\n[extractor.feris]\nk = " << p.feris.k
           << "\nhue_tolerance_deg = " << p.feris.hue_tolerance_deg << "\n";
        hyst(p.feris.hysteresis);
        os << "\n[extractor.canny]\nlow = " << p.canny.low << "\nhigh = " << p.canny.high
           << "\naperture = " << p.canny.aperture << "\n";
    }
    return os.str();
}

} // namespace rfcam
