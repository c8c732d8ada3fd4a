// SPDX-License-Identifier: MIT
// Rig file parsing and writing with toml++, with errors that name file and key.
#include "rig_file.hpp"

#include "read_file.hpp"
#include "toml_text.hpp"

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <map>
#include <sstream>
#include <vector>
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
             auto paper_only = [](const toml::node& m, const std::string& kk) {
                 throw ParseError{kk + ": belongs in [extractor.two_shot_paper] (the paper's Equation 1); the "
                                       "noise-aware two-shot method has no such setting (" + where(m) + ")"};
             };
             apply_table(as_table(n, k), k + ".",
                         {{"k", k_pixels(s.k)},
                          {"hue_tolerance_deg", hue_tolerance(s.hue_tolerance_deg)},
                          {"low", hysteresis_low(s.hysteresis)},
                          {"high", hysteresis_high(s.hysteresis)},
                          {"significance", [&](const toml::node& m, const std::string& kk) {
                               s.significance = static_cast<float>(get_range(m, kk, 0.0, 100.0));
                           }},
                          {"shrink", [&](const toml::node& m, const std::string& kk) {
                               s.shrink = static_cast<float>(get_range(m, kk, 0.0, 100.0));
                           }},
                          {"ring_chroma", [&](const toml::node& m, const std::string& kk) {
                               s.ring_chroma = static_cast<float>(get_range(m, kk, 0.05, 1.0));
                           }},
                          {"line_pooling", [&](const toml::node& m, const std::string& kk) {
                               const auto v = m.value<bool>();
                               if (!v || !m.is_boolean()) throw ParseError{kk + ": expected true or false (" + where(m) + ")"};
                               s.line_pooling = *v;
                           }},
                          // ChainRule (docs/pipeline.md, "Chains of weak candidates")
                          {"chain_min_pixels", [&](const toml::node& m, const std::string& kk) {
                               s.chains.min_pixels = get_int(m, kk, 0, 1 << 20);
                           }},
                          {"chain_elongation", [&](const toml::node& m, const std::string& kk) {
                               s.chains.elongation = static_cast<float>(get_range(m, kk, 0.0, 1.0));
                           }},
                          {"chain_fraction", [&](const toml::node& m, const std::string& kk) {
                               s.chains.fraction = static_cast<float>(get_range(m, kk, 0.0, 1.0));
                           }},
                          {"chain_reach", [&](const toml::node& m, const std::string& kk) {
                               s.chains.reach = get_int(m, kk, 1, 16);
                           }},
                          {"chain_drop", [&](const toml::node& m, const std::string& kk) {
                               s.chains.drop = static_cast<float>(get_range(m, kk, 0.0, 1.0));
                           }},
                          {"chain_bridge_px", [&](const toml::node& m, const std::string& kk) {
                               s.chains.bridge_px = get_int(m, kk, 0, kChainBridgeMaxPx);
                               if (s.chains.bridge_px == 1)
                                   throw ParseError{kk + ": must be 0 (off) or 2.." + std::to_string(kChainBridgeMaxPx) +
                                                    " (a 1-pixel reach is the 8 neighbours) (" + where(m) + ")"};
                           }},
                          {"hs_plane", paper_only},
                          {"normalize", paper_only},
                          {"dark_floor", paper_only}});
             check_hysteresis(s.hysteresis, k);
         }},
        {"two_shot_paper", [&](const toml::node& n, const std::string& k) {
             auto& s = p.two_shot_paper;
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


std::vector<float> float_array(const toml::node& n, const std::string& key) {
    const auto* a = n.as_array();
    if (!a) throw ParseError{key + ": expected an array of numbers (" + where(n) + ")"};
    std::vector<float> v;
    v.reserve(a->size());
    for (std::size_t i = 0; i < a->size(); ++i) {
        const double d = get_number(*a->get(i), key + "[" + std::to_string(i) + "]");
        if (std::abs(d) > 1e30) throw ParseError{key + "[" + std::to_string(i) + "]: out of range (" + where(n) + ")"};
        v.push_back(static_cast<float>(d));
    }
    return v;
}

/// The [noise] table: analog_gain, level, and sigma or sigma_r/sigma_g/sigma_b;
/// optionally sharp_ratio, line_ratio and diagonal_ratio (PoolingRatios, 3 numbers each).
NoiseCurve parse_noise(const toml::table& t, const std::string& table) {
    NoiseCurve c;
    bool have_level = false, have_sigma = false;
    std::array<bool, 3> have_channel{false, false, false};
    std::vector<float> sigma;
    auto channel = [&](std::size_t i) -> Setter {
        return [&, i](const toml::node& n, const std::string& k) {
            c.sigma[i] = float_array(n, k);
            have_channel[i] = true;
        };
    };
    // A PoolingRatios key: three numbers, R, G, B (range checked with the curve).
    auto ratios = [&](std::array<float, 3>& dst) -> Setter {
        return [&dst](const toml::node& n, const std::string& k) {
            const std::vector<float> v = float_array(n, k);
            if (v.size() != 3) throw ParseError{k + ": expected 3 numbers (R, G, B) (" + where(n) + ")"};
            std::copy(v.begin(), v.end(), dst.begin());
        };
    };
    apply_table(t, table + ".", {
        {"analog_gain", [&](const toml::node& n, const std::string& k) { c.analog_gain = get_range(n, k, 1e-3, 1e3); }},
        {"level", [&](const toml::node& n, const std::string& k) {
             c.level = float_array(n, k);
             have_level = true;
         }},
        {"sigma", [&](const toml::node& n, const std::string& k) {
             sigma = float_array(n, k);
             have_sigma = true;
         }},
        {"sigma_r", channel(0)},
        {"sigma_g", channel(1)},
        {"sigma_b", channel(2)},
        {PoolingRatios::kKeys[0], ratios(c.pooling.sharp)},
        {PoolingRatios::kKeys[1], ratios(c.pooling.line)},
        {PoolingRatios::kKeys[2], ratios(c.pooling.diagonal)},
    });
    const bool any_channel = have_channel[0] || have_channel[1] || have_channel[2];
    if (!have_level) throw ParseError{table + ".level: missing (" + where(t) + ")"};
    if (have_sigma && any_channel)
        throw ParseError{table + ".sigma: give either sigma (all channels) or sigma_r, sigma_g and sigma_b, not both (" +
                         where(t) + ")"};
    if (!have_sigma && !any_channel)
        throw ParseError{table + ".sigma: missing (sigma, or sigma_r, sigma_g and sigma_b) (" + where(t) + ")"};
    if (have_sigma) {
        for (auto& s : c.sigma) s = sigma;
    } else {
        static const char* kKey[3] = {"sigma_r", "sigma_g", "sigma_b"};
        for (std::size_t i = 0; i < 3; ++i)
            if (!have_channel[i]) throw ParseError{table + "." + kKey[i] + ": missing (" + where(t) + ")"};
    }
    if (auto e = noise_curve_error(c, have_sigma, table); !e.empty()) throw ParseError{e + " (" + where(t) + ")"};
    return c;
}

/// The shortest decimal text that reads back to the same float (with a '.'
/// or an exponent, so TOML keeps it a float).
std::string float_text(float f) {
    char buf[64];
    for (int prec = 3; prec <= 9; ++prec) {
        std::snprintf(buf, sizeof buf, "%.*g", prec, static_cast<double>(f));
        if (std::strtof(buf, nullptr) == f) break;
    }
    std::string s = buf;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

std::string float_list(const std::vector<float>& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + float_text(v[i]);
    return s + "]";
}

} // namespace

std::string noise_curve_error(const NoiseCurve& c, bool one_sigma, const std::string& table) {
    const std::string problem = c.validate();
    if (problem.empty()) return {};
    static const char* kKey[3] = {"sigma_r", "sigma_g", "sigma_b"};
    auto sigma_key = [&](std::size_t ch) { return table + "." + (one_sigma ? "sigma" : kKey[ch]); };
    std::string key = table + ".level";
    if (!c.level.empty()) {
        bool found = false;
        for (std::size_t ch = 0; ch < 3 && !found; ++ch)
            if (c.sigma[ch].size() != c.level.size()) key = sigma_key(ch), found = true;
        for (std::size_t i = 0; i < c.level.size() && !found; ++i) {
            if (!std::isfinite(c.level[i]) || c.level[i] < 0.0f || c.level[i] > 255.0f ||
                (i > 0 && !(c.level[i] > c.level[i - 1])))
                key = table + ".level", found = true;
            for (std::size_t ch = 0; ch < 3 && !found; ++ch) {
                const float s = c.sigma[ch][i];
                if (!std::isfinite(s) || s <= 0.0f || s > 128.0f) key = sigma_key(ch), found = true;
            }
        }
        if (!found && c.pooling.invalid_key()) key = table + "." + c.pooling.invalid_key(), found = true;
        if (!found) key = table + ".analog_gain";
    }
    return key + ": " + problem;
}

std::string noise_to_toml(const NoiseCurve& c, const std::string& table) {
    if (c.empty()) return {};
    std::string s = "[" + table + "]\nanalog_gain = " + toml_float(c.analog_gain) + "\nlevel = " + float_list(c.level) + "\n";
    if (c.sigma[0] == c.sigma[1] && c.sigma[0] == c.sigma[2]) {
        s += "sigma = " + float_list(c.sigma[0]) + "\n";
    } else {
        static const char* kKey[3] = {"sigma_r", "sigma_g", "sigma_b"};
        for (std::size_t ch = 0; ch < 3; ++ch) s += std::string(kKey[ch]) + " = " + float_list(c.sigma[ch]) + "\n";
    }
    if (!c.pooling.independent()) {
        const auto all = c.pooling.fields();
        for (std::size_t k = 0; k < 3; ++k)
            s += std::string(PoolingRatios::kKeys[k]) + " = " + float_list({all[k]->begin(), all[k]->end()}) + "\n";
    }
    return s;
}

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
            {"noise", [&](const toml::node& n, const std::string& k) {
                 r.noise = parse_noise(as_table(n, k), k);
             }},
        });
        if (!r.noise.empty()) r.params.two_shot.noise = NoiseModel::fit(r.noise);
        r.ring_chroma_given = static_cast<bool>(root.at_path("extractor.two_shot.ring_chroma"));
        if (!have_leds) throw ParseError{"no [[led]] tables: a rig needs at least 2 LEDs"};
        if (auto err = r.rig.validate(); !err.empty()) throw ParseError{err};
    } catch (const ParseError& e) {
        return source_name + ": " + printable(e.message);
    }
    out = std::move(r);
    return {};
}

std::string load_rig_file(const std::string& path, RigFile& out) {
    std::string text;
    if (auto e = read_file_at_most(path, kMaxTomlFileBytes, "a rig file", text, "cannot open rig file"); !e.empty()) return e;
    return parse_rig_toml(text, path, out);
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
        os << "\n[extractor.two_shot]\nk = " << p.two_shot.k << "\nhue_tolerance_deg = " << p.two_shot.hue_tolerance_deg
           << "\nsignificance = " << p.two_shot.significance << "\nshrink = " << p.two_shot.shrink
           << "\nline_pooling = " << (p.two_shot.line_pooling ? "true" : "false");
        // Written only where it is not the ideal ring's, at the stream's precision (a float's 9 digits round trip).
        if (p.two_shot.ring_chroma != 1.0f) os << "\nring_chroma = " << p.two_shot.ring_chroma;
        os << "\nchain_min_pixels = " << p.two_shot.chains.min_pixels
           << "\nchain_elongation = " << p.two_shot.chains.elongation
           << "\nchain_fraction = " << p.two_shot.chains.fraction << "\nchain_reach = " << p.two_shot.chains.reach
           << "\nchain_drop = " << p.two_shot.chains.drop << "\nchain_bridge_px = " << p.two_shot.chains.bridge_px << "\n";
        hyst(p.two_shot.hysteresis);
        const TwoShotParams& paper = p.two_shot_paper;
        os << "\n[extractor.two_shot_paper]\nhs_plane = \"" << hs_plane_name(paper.hs_plane)
           << "\"\nnormalize = " << (paper.normalize ? "true" : "false") << "\ndark_floor = " << paper.dark_floor
           << "\nk = " << paper.k << "\nhue_tolerance_deg = " << paper.hue_tolerance_deg << "\n";
        hyst(paper.hysteresis);
        os << "\n[extractor.conventional]\n";
        hyst(p.conventional.hysteresis);
        os << "\n[extractor.feris]\nk = " << p.feris.k
           << "\nhue_tolerance_deg = " << p.feris.hue_tolerance_deg << "\n";
        hyst(p.feris.hysteresis);
        os << "\n[extractor.canny]\nlow = " << p.canny.low << "\nhigh = " << p.canny.high
           << "\naperture = " << p.canny.aperture << "\n";
    }
    if (!r.noise.empty())
        os << "\n# The camera's temporal noise: sigma of the 8-bit code between frames at each mean level\n"
           << noise_to_toml(r.noise);
    return os.str();
}

} // namespace rfcam
