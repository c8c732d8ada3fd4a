// SPDX-License-Identifier: MIT
// The calibration file: per-LED fitted response and the duties of H and H-bar, TOML, and the MCU table.
#include "calibration_file.hpp"

#include "atomic_file.hpp"
#include "read_file.hpp"
#include "rig_file.hpp"
#include "toml_text.hpp"

#include <rfc_proto.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <toml++/toml.h>

namespace rfcam::calib {

static_assert(kMcuChannels == RFC_CHANNELS, "MCU table: channel count differs from the protocol");
static_assert(kMcuDutyMax == RFC_DUTY_MAX, "MCU table: duty scale differs from the protocol");
static_assert(RFC_PATTERN_SLOTS == 2, "MCU table: H and H-bar are slots 0 and 1");

namespace {

std::string vec(const Vec3d& v) {
    std::string s = "[";
    for (std::size_t i = 0; i < 3; ++i) {
        if (i) s += ", ";
        s += toml_float(v[i]);
    }
    s += ']';
    return s;
}

// ---- parsing: internal exceptions, turned into one error string at the boundary.
struct ParseError {
    std::string message;
};

std::string where(const toml::node& n) { return "line " + std::to_string(n.source().begin.line); }

double number(const toml::node& n, const std::string& key, double lo, double hi) {
    auto v = n.value<double>();
    if (!v) throw ParseError{key + ": expected a number (" + where(n) + ")"};
    if (!std::isfinite(*v) || *v < lo || *v > hi)
        throw ParseError{key + ": " + toml_float(*v) + " is out of range [" + toml_float(lo) + ", " + toml_float(hi) + "] (" + where(n) + ")"};
    return *v;
}

Vec3d triple(const toml::node& n, const std::string& key, double lo, double hi) {
    const auto* a = n.as_array();
    if (!a || a->size() != 3) throw ParseError{key + ": expected 3 numbers (" + where(n) + ")"};
    Vec3d v{};
    for (std::size_t i = 0; i < 3; ++i) v[i] = number(*a->get(i), key + "[" + std::to_string(i) + "]", lo, hi);
    return v;
}

std::string text(const toml::node& n, const std::string& key) {
    auto v = n.value<std::string>();
    if (!v) throw ParseError{key + ": expected a string (" + where(n) + ")"};
    // The writer (toml_string) cannot write control characters back: a file
    // holding one (escaped, "\t" or "\u0001") would not read back the same.
    for (unsigned char c : *v)
        if (c < 0x20 || c == 0x7f) throw ParseError{key + ": control characters are not allowed (" + where(n) + ")"};
    return *v;
}

int edit_distance(const std::string& a, const std::string& b) {
    std::vector<int> row(b.size() + 1);
    for (std::size_t j = 0; j <= b.size(); ++j) row[j] = static_cast<int>(j);
    for (std::size_t i = 1; i <= a.size(); ++i) {
        int prev = row[0];
        row[0] = static_cast<int>(i);
        for (std::size_t j = 1; j <= b.size(); ++j) {
            const int cur = row[j];
            row[j] = std::min({row[j] + 1, row[j - 1] + 1, prev + (a[i - 1] == b[j - 1] ? 0 : 1)});
            prev = cur;
        }
    }
    return row[b.size()];
}

using Setter = std::function<void(const toml::node&, const std::string&)>;

/// Applies every key of `t` through its setter; unknown keys are errors that
/// suggest the nearest known name, and every `required` key must be present.
void apply(const toml::table& t, const std::string& prefix, const std::map<std::string, Setter>& setters,
           const std::set<std::string>& required, const std::string& table_where) {
    std::set<std::string> seen;
    for (const auto& [k, v] : t) {
        const std::string name(k.str());
        auto it = setters.find(name);
        if (it == setters.end()) {
            std::string best;
            int best_d = 3;
            for (const auto& [known, _] : setters)
                if (int d = edit_distance(name, known); d < best_d) best_d = d, best = known;
            throw ParseError{"unknown key '" + prefix + name + "'" + (best.empty() ? "" : " (did you mean '" + prefix + best + "'?)") +
                             " (" + where(v) + ")"};
        }
        it->second(v, prefix + name);
        seen.insert(name);
    }
    for (const std::string& r : required)
        if (!seen.count(r)) throw ParseError{"missing key '" + prefix + r + "'" + table_where};
}

std::vector<float> numbers(const toml::node& n, const std::string& key) {
    const auto* a = n.as_array();
    if (!a) throw ParseError{key + ": expected an array of numbers (" + where(n) + ")"};
    std::vector<float> v;
    for (std::size_t i = 0; i < a->size(); ++i) {
        const std::string ki = key + "[" + std::to_string(i) + "]";
        auto x = a->get(i)->value<double>();
        if (!x) throw ParseError{ki + ": expected a number (" + where(n) + ")"};
        if (!std::isfinite(*x) || std::abs(*x) > 1e30) throw ParseError{ki + ": must be a finite number (" + where(n) + ")"};
        v.push_back(static_cast<float>(*x));
    }
    return v;
}

/// [noise]: the same keys as the rig file's (rig_file.hpp): analog_gain,
/// level, and sigma or sigma_r, sigma_g and sigma_b; optionally sharp_ratio,
/// line_ratio and diagonal_ratio (PoolingRatios).
NoiseCurve parse_noise(const toml::table& t, const std::string& k) {
    NoiseCurve c;
    std::vector<float> sigma;
    bool have_sigma = false;
    std::array<bool, 3> have{false, false, false};
    auto channel = [&](std::size_t i) -> Setter {
        return [&, i](const toml::node& m, const std::string& kk) {
            c.sigma[i] = numbers(m, kk);
            have[i] = true;
        };
    };
    // A PoolingRatios key: three numbers, R, G, B (range checked with the curve).
    auto ratios = [&](std::array<float, 3>& dst) -> Setter {
        return [&dst](const toml::node& m, const std::string& kk) {
            const std::vector<float> v = numbers(m, kk);
            if (v.size() != 3) throw ParseError{kk + ": expected 3 numbers (R, G, B) (" + where(m) + ")"};
            std::copy(v.begin(), v.end(), dst.begin());
        };
    };
    apply(t, k + ".",
          {{"analog_gain", [&](const toml::node& m, const std::string& kk) { c.analog_gain = number(m, kk, 1e-3, 1e3); }},
           {"level", [&](const toml::node& m, const std::string& kk) { c.level = numbers(m, kk); }},
           {"sigma",
            [&](const toml::node& m, const std::string& kk) {
                sigma = numbers(m, kk);
                have_sigma = true;
            }},
           {"sigma_r", channel(0)},
           {"sigma_g", channel(1)},
           {"sigma_b", channel(2)},
           {PoolingRatios::kKeys[0], ratios(c.pooling.sharp)},
           {PoolingRatios::kKeys[1], ratios(c.pooling.line)},
           {PoolingRatios::kKeys[2], ratios(c.pooling.diagonal)}},
          {"level"}, " in [" + k + "] (" + where(t) + ")");
    const bool any = have[0] || have[1] || have[2];
    if (have_sigma && any)
        throw ParseError{k + ".sigma: give either sigma (all channels) or sigma_r, sigma_g and sigma_b, not both (" + where(t) + ")"};
    if (!have_sigma && !any)
        throw ParseError{"missing key '" + k + ".sigma' (or sigma_r, sigma_g and sigma_b) in [" + k + "] (" + where(t) + ")"};
    static const char* kKey[3] = {"sigma_r", "sigma_g", "sigma_b"};
    if (have_sigma)
        for (auto& s : c.sigma) s = sigma;
    else
        for (std::size_t i = 0; i < 3; ++i)
            if (!have[i]) throw ParseError{"missing key '" + k + "." + kKey[i] + "' in [" + k + "] (" + where(t) + ")"};
    if (auto e = noise_curve_error(c, have_sigma, k); !e.empty()) throw ParseError{e + " (" + where(t) + ")"};
    return c;
}

} // namespace

NoiseCurve calibration_noise(const CalibrationData& data, const std::string& source, const NoiseCurve& rig_noise,
                             std::string& warning) {
    warning.clear();
    if (!data.noise.empty()) return data.noise;
    if (!rig_noise.empty()) {
        warning = source + " has no [noise] (calibrated before the noise measurement?): the rig file's noise curve "
                           "instead; run `calibrate` again to measure this camera's";
        return rig_noise;
    }
    warning = source + " has no [noise] (calibrated before the noise measurement?): the default sensor's noise "
                       "curve instead; run `calibrate` again to measure this camera's";
    return NoiseCurve::default_sensor();
}

std::string to_toml(const CalibrationData& d) {
    std::ostringstream o;
    o << "# rfcam LED calibration (docs/calibration.md). Written by `calibrate`; the\n"
         "# previous calibration is kept as <file>.prev.\n"
         "#\n"
         "# Per LED: the fitted response observed = a * max(0, duty - dead_zone)\n"
         "# (= a * duty + b with every sub-LED on), camera RGB in fractions of full\n"
         "# scale at exposure_ms, ambient subtracted; a's rows are camera R, G, B, its\n"
         "# columns the sub-LEDs R, G, B (off-diagonal = cross-talk). h_duty and\n"
         "# hbar_duty light the LED at hue_deg and hue_deg + 180 with HSV value `value`.\n\n"
      << "[calibration]\nformat = " << d.format << "\ncreated_utc = " << toml_string(d.created_utc)
      << "\nsource = " << toml_string(d.source) << "\nmethod = " << toml_string(d.method) << "\nexposure_ms = " << toml_float(d.exposure_ms)
      << "\nmax_duty = " << toml_float(d.max_duty) << "\nvalue = " << toml_float(d.value) << "\nsaturation = " << toml_float(d.saturation) << "\nroi = [" << d.roi[0] << ", " << d.roi[1]
      << ", " << d.roi[2] << ", " << d.roi[3] << "] # x, y, width, height (pixels)\n";
    if (!d.tone_curve.empty()) o << "tone_curve = " << toml_string(d.tone_curve) << " # frames decoded with it before the fits\n";
    for (std::size_t i = 0; i < d.leds.size(); ++i) {
        const LedCalibration& l = d.leds[i];
        o << "\n[[led]]\nindex = " << i << "\nangle_deg = " << toml_float(l.angle_deg) << "\nhue_deg = " << toml_float(l.hue_deg)
          << "\na = [" << vec(l.model.a[0]) << ", " << vec(l.model.a[1]) << ", " << vec(l.model.a[2]) << "]"
          << "\ndead_zone = " << vec(l.model.dead_zone) << "\nb = " << vec(l.model.offset())
          << " # = -a * dead_zone\nresidual = " << toml_float(l.model.residual) << " # relative RMS of the fit\nh_duty = "
          << vec(l.h_duty) << "\nhbar_duty = " << vec(l.hbar_duty) << "\n";
        if (l.h_saturation >= 0.0)
            o << "h_hue_deg = " << toml_float(l.h_hue_deg) << " # measured\nh_saturation = " << toml_float(l.h_saturation)
              << "\nhbar_hue_deg = " << toml_float(l.hbar_hue_deg) << "\nhbar_saturation = " << toml_float(l.hbar_saturation) << "\n";
    }
    if (!d.noise.empty())
        o << "\n# The camera's temporal noise on the white target (EMVA 1288): per mean 8-bit\n"
             "# code level, sigma = sqrt(var(frame1 - frame2) / 2) between two frames of the\n"
             "# same light, per channel (sigma: all three alike). For the two-shot extractor.\n"
          << noise_to_toml(d.noise);
    return o.str();
}

std::string parse_calibration_toml(std::string_view text_in, const std::string& source_name, CalibrationData& out) {
    toml::table root;
    if (auto err = parse_toml_text(text_in, source_name, root); !err.empty()) return err;
    CalibrationData d;
    d.format = 0;
    try {
        bool have_leds = false;
        apply(root, "",
              {{"calibration",
                [&](const toml::node& n, const std::string& k) {
                    const auto* t = n.as_table();
                    if (!t) throw ParseError{k + ": expected a table (" + where(n) + ")"};
                    apply(*t, k + ".",
                          {{"format",
                            [&](const toml::node& m, const std::string& kk) {
                                auto v = m.value_exact<std::int64_t>();
                                if (!v) throw ParseError{kk + ": expected an integer (" + where(m) + ")"};
                                if (*v != CalibrationData::kFormat)
                                    throw ParseError{kk + ": format " + std::to_string(*v) + " is not supported (this build reads " +
                                                     std::to_string(CalibrationData::kFormat) + ")"};
                                d.format = static_cast<int>(*v);
                            }},
                           {"created_utc", [&](const toml::node& m, const std::string& kk) { d.created_utc = text(m, kk); }},
                           {"source", [&](const toml::node& m, const std::string& kk) { d.source = text(m, kk); }},
                           {"method",
                            [&](const toml::node& m, const std::string& kk) {
                                d.method = text(m, kk);
                                if (d.method != "per-led" && d.method != "shared")
                                    throw ParseError{kk + ": expected \"per-led\" or \"shared\" (" + where(m) + ")"};
                            }},
                           {"exposure_ms", [&](const toml::node& m, const std::string& kk) { d.exposure_ms = number(m, kk, 1e-6, 1e5); }},
                           {"max_duty", [&](const toml::node& m, const std::string& kk) { d.max_duty = number(m, kk, 1e-3, 1.0); }},
                           {"value", [&](const toml::node& m, const std::string& kk) { d.value = number(m, kk, 0.0, 100.0); }},
                           {"saturation", [&](const toml::node& m, const std::string& kk) { d.saturation = number(m, kk, 0.0, 1.0); }},
                           {"tone_curve",
                            [&](const toml::node& m, const std::string& kk) {
                                d.tone_curve = text(m, kk);
                                if (d.tone_curve.empty()) throw ParseError{kk + ": must not be empty (" + where(m) + ")"};
                            }},
                           {"roi",
                            [&](const toml::node& m, const std::string& kk) {
                                const auto* a = m.as_array();
                                if (!a || a->size() != 4) throw ParseError{kk + ": expected [x, y, width, height] (" + where(m) + ")"};
                                for (std::size_t i = 0; i < 4; ++i) {
                                    auto v = a->get(i)->value_exact<std::int64_t>();
                                    if (!v || *v < 0 || *v > 100000)
                                        throw ParseError{kk + ": expected 4 non-negative integers (" + where(m) + ")"};
                                    d.roi[i] = static_cast<int>(*v);
                                }
                            }}},
                          {"format", "exposure_ms", "max_duty", "value", "saturation", "method"}, " in [calibration]");
                }},
               {"led",
                [&](const toml::node& n, const std::string& k) {
                    const auto* arr = n.as_array();
                    if (!arr || !arr->is_array_of_tables()) throw ParseError{k + ": expected [[led]] tables (" + where(n) + ")"};
                    have_leds = true;
                    for (std::size_t i = 0; i < arr->size(); ++i) {
                        const toml::table& t = *arr->get(i)->as_table();
                        LedCalibration l;
                        const std::string p = "led[" + std::to_string(i) + "].";
                        apply(t, p,
                              {{"index",
                                [&](const toml::node& m, const std::string& kk) {
                                    auto v = m.value_exact<std::int64_t>();
                                    if (!v || *v != static_cast<std::int64_t>(i))
                                        throw ParseError{kk + ": expected " + std::to_string(i) + " ([[led]] tables in ring order) (" +
                                                         where(m) + ")"};
                                }},
                               {"angle_deg", [&](const toml::node& m, const std::string& kk) { l.angle_deg = number(m, kk, -360.0, 720.0); }},
                               {"hue_deg", [&](const toml::node& m, const std::string& kk) { l.hue_deg = number(m, kk, -360.0, 720.0); }},
                               {"a",
                                [&](const toml::node& m, const std::string& kk) {
                                    const auto* rows = m.as_array();
                                    if (!rows || rows->size() != 3) throw ParseError{kk + ": expected 3 rows of 3 numbers (" + where(m) + ")"};
                                    for (std::size_t r = 0; r < 3; ++r)
                                        l.model.a[r] = triple(*rows->get(r), kk + "[" + std::to_string(r) + "]", -100.0, 100.0);
                                }},
                               {"dead_zone", [&](const toml::node& m, const std::string& kk) { l.model.dead_zone = triple(m, kk, 0.0, 1.0); }},
                               // b = -a * dead_zone is written for the reader's sake (recomputed, not
                               // read): up to 3 x 100 x 1 in size with a and dead_zone in range.
                               {"b", [&](const toml::node& m, const std::string& kk) { (void)triple(m, kk, -300.0, 300.0); }},
                               {"residual", [&](const toml::node& m, const std::string& kk) { l.model.residual = number(m, kk, 0.0, 100.0); }},
                               {"h_duty", [&](const toml::node& m, const std::string& kk) { l.h_duty = triple(m, kk, 0.0, 1.0); }},
                               {"hbar_duty", [&](const toml::node& m, const std::string& kk) { l.hbar_duty = triple(m, kk, 0.0, 1.0); }},
                               {"h_hue_deg", [&](const toml::node& m, const std::string& kk) { l.h_hue_deg = number(m, kk, 0.0, 360.0); }},
                               {"h_saturation", [&](const toml::node& m, const std::string& kk) { l.h_saturation = number(m, kk, 0.0, 1.0); }},
                               {"hbar_hue_deg", [&](const toml::node& m, const std::string& kk) { l.hbar_hue_deg = number(m, kk, 0.0, 360.0); }},
                               {"hbar_saturation",
                                [&](const toml::node& m, const std::string& kk) { l.hbar_saturation = number(m, kk, 0.0, 1.0); }}},
                              {"index", "angle_deg", "hue_deg", "a", "dead_zone", "residual", "h_duty", "hbar_duty"},
                              " in [[led]] " + std::to_string(i) + " (" + where(t) + ")");
                        // The measured hue and saturation of H and H-bar are written as a
                        // group of four (or not at all): refuse part of the group, which
                        // would be written back as out-of-range placeholders.
                        static const char* kMeasured[4] = {"h_hue_deg", "h_saturation", "hbar_hue_deg", "hbar_saturation"};
                        std::string present, missing;
                        for (const char* m : kMeasured) {
                            std::string& list = t.contains(m) ? present : missing;
                            list += (list.empty() ? "" : ", ") + p + m;
                        }
                        if (!present.empty() && !missing.empty())
                            throw ParseError{"missing key '" + missing.substr(0, missing.find(',')) + "': " + present +
                                             " given without " + missing +
                                             " (the measured hue and saturation of H and H-bar come together) (" + where(t) + ")"};
                        d.leds.push_back(l);
                    }
                }},
               {"noise",
                [&](const toml::node& n, const std::string& k) {
                    const auto* t = n.as_table();
                    if (!t) throw ParseError{k + ": expected a table (" + where(n) + ")"};
                    d.noise = parse_noise(*t, k);
                }}},
              {"calibration"}, "");
        if (!have_leds || d.leds.empty()) throw ParseError{"no [[led]] tables"};
        for (const LedCalibration& l : d.leds)
            for (std::size_t k = 0; k < 3; ++k)
                if (l.h_duty[k] > d.max_duty + 1e-9 || l.hbar_duty[k] > d.max_duty + 1e-9)
                    throw ParseError{"a duty exceeds calibration.max_duty (" + toml_float(d.max_duty) + ")"};
    } catch (const ParseError& e) {
        // Keys are quoted as written: escaped, so the error stays one printable line.
        return source_name + ": " + printable(e.message);
    }
    out = std::move(d);
    return {};
}

std::string load_calibration_file(const std::string& path, CalibrationData& out) {
    std::string content;
    if (auto e = read_file_at_most(path, kMaxTomlFileBytes, "a calibration file", content); !e.empty()) return e;
    return parse_calibration_toml(content, path, out);
}

std::string save_calibration_file(const std::string& path, const CalibrationData& data) {
    return write_file_atomic(path, to_toml(data), true);
}

std::uint16_t to_mcu_duty(double duty) {
    if (!(duty > 0.0)) return 0;
    return static_cast<std::uint16_t>(std::lround(std::min(duty, 1.0) * kMcuDutyMax));
}

std::string mcu_duty_table(const CalibrationData& data, McuDutyTable& out, std::uint16_t channel_duty_max,
                           std::uint32_t total_duty_max) {
    if (data.leds.size() * 3 != kMcuChannels)
        return "the MCU drives " + std::to_string(kMcuChannels / 3) + " LEDs, the calibration has " +
               std::to_string(data.leds.size());
    McuDutyTable t{};
    for (int slot = 0; slot < 2; ++slot) {
        std::uint32_t total = 0;
        for (std::size_t i = 0; i < data.leds.size(); ++i) {
            const Vec3d& d = slot ? data.leds[i].hbar_duty : data.leds[i].h_duty;
            for (std::size_t k = 0; k < 3; ++k) {
                const std::uint16_t v = to_mcu_duty(d[k]);
                if (v > channel_duty_max)
                    return std::string(slot ? "H-bar" : "H") + ": LED " + std::to_string(i) + " channel " + "RGB"[k] +
                           " duty " + std::to_string(v) + " exceeds the MCU channel limit " + std::to_string(channel_duty_max);
                t[static_cast<std::size_t>(slot)][3 * i + k] = v;
                total += v;
            }
        }
        if (total > total_duty_max)
            return std::string(slot ? "H-bar" : "H") + ": total duty " + std::to_string(total) +
                   " exceeds the MCU total limit " + std::to_string(total_duty_max);
    }
    out = t;
    return {};
}

std::vector<float> pattern_duties(const CalibrationData& data, int slot) {
    std::vector<float> d;
    d.reserve(data.leds.size() * 3);
    for (const LedCalibration& l : data.leds)
        for (double v : slot ? l.hbar_duty : l.h_duty)
            d.push_back(static_cast<float>(to_mcu_duty(v)) / static_cast<float>(kMcuDutyMax)); // as the MCU lights it
    return d;
}

} // namespace rfcam::calib
