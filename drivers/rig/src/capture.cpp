// SPDX-License-Identifier: MIT
// Whole captures (every LED state + ground truth), scene.toml round trip, and output files.
#include "rfcam/rig/capture.hpp"

#include "rfcam/pipeline/average.hpp"

#include "image_io.hpp"
#include "read_file.hpp"
#include "rfcam/rig/patterns.hpp"
#include "rig_file.hpp"
#include "sim_math.hpp"
#include "toml_text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <sstream>
#include <toml++/toml.h>

namespace rfcam::sim {

SimConfig default_config(std::string_view scene, std::uint64_t seed, int leds) {
    SimConfig c;
    c.scene.name = std::string(scene);
    c.scene.seed = seed;
    c.ring = RingModel::regular(leds);
    c.rig_name = "rainbow-" + std::to_string(leds);
    return c;
}

Frames CaptureSet::frames() const {
    Frames f;
    f.m1 = m1.view();
    f.m2 = m2.view();
    if (!white.pixels.empty()) f.white = white.view();
    if (!ambient.pixels.empty()) f.ambient = ambient.view();
    for (const ColorImage& im : flashes) f.flashes.push_back(im.view());
    return f;
}

std::uint64_t image_noise_seed(std::uint64_t scene_seed, int image_id) {
    return mix64(scene_seed * 0x9E3779B97F4A7C15ull + static_cast<std::uint64_t>(image_id));
}

std::string render_capture_set(const SimConfig& config, CaptureSet& out, const CaptureOptions& options) {
    VirtualRig rig;
    return render_capture_set(config, rig, out, options);
}

std::string render_capture_set(const SimConfig& config, VirtualRig& rig, CaptureSet& out,
                               const CaptureOptions& options) {
    if (auto e = make_scene(config.scene, out.scene); !e.empty()) return e;
    out.ring = config.ring;
    if (config.led_spread > 0.0) out.ring.randomize_response(config.led_spread, config.scene.seed);
    if (!(config.low_light_gain >= 1.0 && config.low_light_gain <= 1000.0))
        return "low_light_gain must be in 1..1000";
    if (config.pairs < 1 || config.pairs > PairAverage::kMaxPairs)
        return "pairs must be in 1.." + std::to_string(PairAverage::kMaxPairs);
    if (config.low_light_gain > 1.0) {
        // The exposure the scene gets with all of its light caps auto
        // exposure; with 1/g of the light the gain rises by g instead.
        if (auto e = rig.setup(out.scene, out.ring, config.light, config.sensor); !e.empty()) return e;
        LightModel dim = config.light;
        dim.led_power_per_ms /= config.low_light_gain;
        for (double& a : dim.ambient_per_ms) a /= config.low_light_gain;
        if (dim.ref_distance_mm <= 0.0) dim.ref_distance_mm = rig.ref_distance_mm();
        SensorModel capped = config.sensor;
        capped.ae_max_exposure_ms = rig.exposure_ms();
        capped.ae_max_gain = std::max(capped.ae_max_gain, rig.analog_gain() * config.low_light_gain);
        if (auto e = rig.setup(out.scene, out.ring, dim, capped); !e.empty()) return e;
    } else if (auto e = rig.setup(out.scene, out.ring, config.light, config.sensor); !e.empty()) {
        return e;
    }
    if (auto e = compute_ground_truth(out.scene, out.ring, out.truth); !e.empty()) return e;
    out.exposure_ms = rig.exposure_ms();
    out.analog_gain = rig.analog_gain();
    out.noise = rig.noise_curve();
    out.unmixed = false;
    ColourUnmixer unmixer;
    if (options.unmix_colour && !config.sensor.camera_colour().identity()) {
        if (config.sensor.black_level_dn != 0.0) return "unmixing the colour matrix needs black_level_dn 0";
        if (auto e = unmixer.configure(config.sensor.camera_colour()); !e.empty()) return e;
        out.noise = rig.sensor().without_matrix().noise_curve(default_noise_levels(), rig.analog_gain(), rig.exposure_ms());
        out.unmixed = true;
    }
    out.ref_distance_mm = rig.ref_distance_mm();
    const Rig& r = out.ring.rig;
    const std::uint64_t seed = config.scene.seed;
    double scale = config.flash_exposure_scale;
    if (scale <= 0.0) {
        double white = 0.0;
        for (float d : duty_white(r)) white += d;
        scale = std::max(1.0, white / 3.0);
    }
    // The single flashes need `scale` times M1's light. Auto exposure gives
    // it as M1's does: exposure up to its longest (a frame's time), then
    // analog gain up to its limit (dimmer frames beyond that).
    out.flash_exposure_ms = out.exposure_ms * scale;
    out.flash_analog_gain = out.analog_gain;
    const SensorModel& sensor = config.sensor;
    if (sensor.auto_exposure && sensor.ae_max_exposure_ms > 0.0 && out.flash_exposure_ms > sensor.ae_max_exposure_ms) {
        const double wanted = out.analog_gain * out.flash_exposure_ms / sensor.ae_max_exposure_ms;
        out.flash_analog_gain = std::min(wanted, std::max(out.analog_gain, sensor.ae_max_gain));
        out.flash_exposure_ms = sensor.ae_max_exposure_ms;
    }
    auto shot = [&](const std::vector<float>& duty, int id, ColorImage& img, double exposure_ms = 0.0,
                    double analog_gain = 0.0) {
        FrameRequest req;
        req.duty = duty;
        req.exposure_ms = exposure_ms;
        req.analog_gain = analog_gain;
        req.noise_seed = image_noise_seed(seed, id);
        return rig.render(req, img);
    };
    if (auto e = shot(duty_m1(r), 1, out.m1); !e.empty()) return e;
    if (auto e = shot(duty_m2(r), 2, out.m2); !e.empty()) return e;
    if (config.pairs > 1) {
        PairAverage avg;
        if (auto e = avg.add(out.m1.view(), out.m2.view()); !e.empty()) return e;
        ColorImage a, b;
        for (int j = 1; j < config.pairs; ++j) {
            if (auto e = shot(duty_m1(r), 1000 + 2 * j, a); !e.empty()) return e;
            if (auto e = shot(duty_m2(r), 1001 + 2 * j, b); !e.empty()) return e;
            if (auto e = avg.add(a.view(), b.view()); !e.empty()) return e;
        }
        avg.mean(out.m1, out.m2);
        out.noise = out.noise.averaged(config.pairs);
    }
    out.white = ColorImage{};
    out.ambient = ColorImage{};
    out.flashes.clear();
    if (options.white)
        if (auto e = shot(duty_white(r), 3, out.white); !e.empty()) return e;
    if (options.ambient)
        if (auto e = shot(duty_off(r), 4, out.ambient, out.flash_exposure_ms, out.flash_analog_gain); !e.empty()) return e;
    if (options.flashes) {
        out.flashes.resize(static_cast<std::size_t>(r.size()));
        for (int i = 0; i < r.size(); ++i)
            if (auto e = shot(duty_flash(r, i), 16 + i, out.flashes[static_cast<std::size_t>(i)], out.flash_exposure_ms,
                                 out.flash_analog_gain);
                !e.empty())
                return e;
    }
    if (out.unmixed) {
        for (ColorImage* img : {&out.m1, &out.m2, &out.white, &out.ambient}) unmixer.apply(*img);
        for (ColorImage& f : out.flashes) unmixer.apply(f);
    }
    return {};
}

// ------------------------------------------------------------- scene.toml

namespace {

template <std::size_t N> std::string arr(const std::array<float, N>& a) {
    std::string s = "[";
    for (std::size_t i = 0; i < N; ++i) s += (i ? ", " : "") + toml_float(a[i]);
    return s + "]";
}

std::string darr(const std::array<double, 3>& a) {
    std::string s = "[";
    for (std::size_t i = 0; i < 3; ++i) s += (i ? ", " : "") + toml_float(a[i]);
    return s + "]";
}

} // namespace

std::string config_to_toml(const SimConfig& c, const CaptureSet* r) {
    std::ostringstream o;
    o << "# rfcam virtual rig: every parameter of this render.\n"
      << "# Re-render with: rfcam sim render --from scene.toml --out DIR\n\n"
      << "[scene]\nname = " << toml_string(c.scene.name) << "\nseed = " << c.scene.seed << "\nwidth = " << c.scene.width
      << "\nheight = " << c.scene.height << "\nsize_given = " << (c.scene.size_given ? "true" : "false")
      << "\nbaseline_mm = " << toml_float(c.scene.baseline_mm) << "\n";
    if (!c.scene.data_dir.empty()) o << "data_dir = " << toml_string(c.scene.data_dir) << "\n";
    o << "\n[ring]\nname = " << toml_string(c.rig_name) << "\nradius_mm = " << toml_float(c.ring.radius_mm)
      << "\nfalloff_exponent = " << toml_float(c.ring.falloff_exponent) << "\nled_spread = " << toml_float(c.led_spread) << "\n";
    for (std::size_t i = 0; i < c.ring.rig.leds.size(); ++i) {
        o << "\n[[ring.led]]\nangle_deg = " << toml_float(c.ring.rig.leds[i].angle_deg)
          << "\nhue_deg = " << toml_float(c.ring.rig.leds[i].hue_deg) << "\n";
        if (c.led_spread <= 0.0 && !c.ring.response.empty() && !c.ring.response[i].is_ideal()) {
            const LedResponse& lr = c.ring.response[i];
            o << "gain = " << arr(lr.gain) << "\noffset = " << arr(lr.offset) << "\ncrosstalk = [" << arr(lr.crosstalk[0])
              << ", " << arr(lr.crosstalk[1]) << ", " << arr(lr.crosstalk[2]) << "]\n";
        }
    }
    const LightModel& l = c.light;
    o << "\n[light]\nled_power_per_ms = " << toml_float(l.led_power_per_ms) << "\nref_distance_mm = " << toml_float(l.ref_distance_mm)
      << "\nambient_per_ms = [" << toml_float(l.ambient_per_ms[0]) << ", " << toml_float(l.ambient_per_ms[1]) << ", "
      << toml_float(l.ambient_per_ms[2]) << "]\nambient_diffuse = " << toml_float(l.ambient_diffuse) << "\nfar_field = " << (l.far_field ? "true" : "false")
      << "\nlow_light_gain = " << toml_float(c.low_light_gain) << "\n";
    const SensorModel& s = c.sensor;
    o << "\n[sensor]\nauto_exposure = " << (s.auto_exposure ? "true" : "false") << "\nae_target = " << toml_float(s.ae_target)
      << "\nae_percentile = " << toml_float(s.ae_percentile) << "\nexposure_ms = " << toml_float(s.exposure_ms)
      << "\nae_max_exposure_ms = " << toml_float(s.ae_max_exposure_ms) << "\nae_max_gain = " << toml_float(s.ae_max_gain)
      << "\nanalog_gain = " << toml_float(s.analog_gain) << "\nfull_well_e = " << toml_float(s.full_well_e)
      << "\nread_noise_e = " << toml_float(s.read_noise_e) << "\ndark_current_e_per_s = " << toml_float(s.dark_current_e_per_s)
      << "\nprnu = " << toml_float(s.prnu) << "\nadc_bits = " << s.adc_bits
      << "\nblack_level_dn = " << toml_float(s.black_level_dn)
      << "\ntone_curve = " << toml_string(tone_curve_name(s.tone))
      << "\ngamma = " << toml_float(s.gamma) << "\nnoise = " << (s.noise ? "true" : "false")
      << "\nblur_sigma_px = " << toml_float(s.blur_sigma_px) << "\ndemosaic = " << (s.demosaic ? "true" : "false")
      << "\nwhite_balance = " << darr(s.white_balance) << "\nccm = [" << darr(s.ccm[0]) << ", " << darr(s.ccm[1]) << ", "
      << darr(s.ccm[2]) << "]" << "\ncolour_response = [" << darr(s.colour_response[0]) << ", " << darr(s.colour_response[1])
      << ", " << darr(s.colour_response[2]) << "]"
      << "\nflash_exposure_scale = " << toml_float(c.flash_exposure_scale)
      << "\npairs = " << c.pairs
      << "\n";
    if (r) {
        int edges = 0;
        for (int y = 0; y < r->truth.edges.height(); ++y)
            for (int x = 0; x < r->truth.edges.width(); ++x) edges += r->truth.edges.at(x, y) != 0;
        o << "\n# What setup derived (informational; ignored when read back).\n[derived]\n"
          << "width = " << r->scene.width() << "\nheight = " << r->scene.height()
          << "\nfocal_px = " << toml_float(r->scene.camera.focal_px) << "\nexposure_ms = " << toml_float(r->exposure_ms) << "\nanalog_gain = " << toml_float(r->analog_gain) << "\nref_distance_mm = " << toml_float(r->ref_distance_mm)
          << "\nflash_exposure_ms = " << toml_float(r->flash_exposure_ms)
          << "\nflash_analog_gain = " << toml_float(r->flash_analog_gain)
          << "\ngt_edge_pixels = " << edges << "\n";
    }
    return o.str();
}

namespace {

/// Strict reading: every key known, every value of the right type and range.
class Reader {
public:
    explicit Reader(std::string source) : src_(std::move(source)) {}
    std::string error;

    using Handler = std::function<void(const toml::node&, const std::string& key)>;
    void table(const toml::node& n, const std::string& prefix, const std::map<std::string, Handler>& keys) {
        const toml::table* t = n.as_table();
        if (!t) return fail(prefix, "must be a table");
        for (auto&& [k, v] : *t) {
            const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
            auto it = keys.find(std::string(k.str()));
            if (it == keys.end()) return fail(key, "unknown key");
            it->second(v, key);
            if (!error.empty()) return;
        }
    }
    Handler number(double& out, double lo, double hi) {
        return [this, &out, lo, hi](const toml::node& n, const std::string& k) {
            std::optional<double> v = n.value<double>();
            if (!v || !std::isfinite(*v) || *v < lo || *v > hi)
                return fail(k, "must be a number in " + toml_float(lo) + " .. " + toml_float(hi));
            out = *v;
        };
    }
    Handler fnumber(float& out, double lo, double hi) {
        return [this, &out, lo, hi](const toml::node& n, const std::string& k) {
            double d = 0;
            number(d, lo, hi)(n, k);
            out = static_cast<float>(d);
        };
    }
    Handler integer(std::int64_t& out, std::int64_t lo, std::int64_t hi) {
        return [this, &out, lo, hi](const toml::node& n, const std::string& k) {
            std::optional<std::int64_t> v = n.is_integer() ? n.value<std::int64_t>() : std::nullopt;
            if (!v || *v < lo || *v > hi)
                return fail(k, "must be an integer in " + std::to_string(lo) + " .. " + std::to_string(hi));
            out = *v;
        };
    }
    Handler boolean(bool& out) {
        return [this, &out](const toml::node& n, const std::string& k) {
            if (!n.is_boolean()) return fail(k, "must be true or false");
            out = *n.value<bool>();
        };
    }
    Handler string(std::string& out) {
        return [this, &out](const toml::node& n, const std::string& k) {
            if (!n.is_string()) return fail(k, "must be a string");
            out = *n.value<std::string>();
        };
    }
    template <std::size_t N> Handler farray(std::array<float, N>& out, double lo, double hi) {
        return [this, &out, lo, hi](const toml::node& n, const std::string& k) {
            const toml::array* a = n.as_array();
            if (!a || a->size() != N) return fail(k, "must be an array of " + std::to_string(N) + " numbers");
            for (std::size_t i = 0; i < N && error.empty(); ++i) fnumber(out[i], lo, hi)((*a)[i], k);
        };
    }
    Handler darray(std::array<double, 3>& out, double lo, double hi) {
        return [this, &out, lo, hi](const toml::node& n, const std::string& k) {
            const toml::array* a = n.as_array();
            if (!a || a->size() != 3) return fail(k, "must be an array of 3 numbers");
            for (std::size_t i = 0; i < 3 && error.empty(); ++i) number(out[i], lo, hi)((*a)[i], k);
        };
    }
    void fail(const std::string& key, const std::string& what) {
        if (error.empty()) error = src_ + ": " + printable(key) + ": " + printable(what);
    }

private:
    std::string src_;
};

} // namespace

std::string parse_config_toml(std::string_view text, const std::string& source_name, SimConfig& out) {
    toml::table root;
    if (auto err = parse_toml_text(text, source_name, root); !err.empty()) return err;
    SimConfig c;
    c.ring.rig.leds.clear();
    Reader rd(source_name);
    std::int64_t seed = 1, width = c.scene.width, height = c.scene.height;
    std::array<double, 3> amb = c.light.ambient_per_ms;
    std::vector<LedResponse> responses;
    bool any_response = false;
    std::int64_t adc_bits = c.sensor.adc_bits;
    std::int64_t pairs = c.pairs;
    bool tone_given = false, gamma_given = false, response_given = false;
    rd.table(root, "", {
        {"scene", [&](const toml::node& n, const std::string& k) {
             rd.table(n, k, {{"name", rd.string(c.scene.name)},
                             {"seed", rd.integer(seed, 0, std::numeric_limits<std::int64_t>::max())},
                             {"width", rd.integer(width, 16, 4096)},
                             {"height", rd.integer(height, 16, 4096)},
                             {"size_given", rd.boolean(c.scene.size_given)},
                             {"baseline_mm", rd.number(c.scene.baseline_mm, 1e-3, 1e6)},
                             {"data_dir", rd.string(c.scene.data_dir)}});
         }},
        {"ring", [&](const toml::node& n, const std::string& k) {
             rd.table(n, k, {
                 {"name", rd.string(c.rig_name)},
                 {"radius_mm", rd.number(c.ring.radius_mm, 1e-3, 1e4)},
                 {"falloff_exponent", rd.number(c.ring.falloff_exponent, 0.0, 100.0)},
                 {"led_spread", rd.number(c.led_spread, 0.0, 0.5)},
                 {"led", [&](const toml::node& ln, const std::string& lk) {
                      const toml::array* a = ln.as_array();
                      if (!a) return rd.fail(lk, "must be an array of tables ([[ring.led]])");
                      for (std::size_t i = 0; i < a->size() && rd.error.empty(); ++i) {
                          Led led;
                          LedResponse resp;
                          std::array<float, 3> x0 = resp.crosstalk[0], x1 = resp.crosstalk[1], x2 = resp.crosstalk[2];
                          bool has_x = false;
                          const std::string key = lk + "[" + std::to_string(i) + "]";
                          rd.table((*a)[i], key, {
                              {"angle_deg", rd.number(led.angle_deg, -360.0, 720.0)},
                              {"hue_deg", rd.number(led.hue_deg, -360.0, 720.0)},
                              {"gain", [&](const toml::node& v, const std::string& kk) { any_response = true; rd.farray(resp.gain, 0.0, 10.0)(v, kk); }},
                              {"offset", [&](const toml::node& v, const std::string& kk) { any_response = true; rd.farray(resp.offset, 0.0, 1.0)(v, kk); }},
                              {"crosstalk", [&](const toml::node& v, const std::string& kk) {
                                   any_response = has_x = true;
                                   const toml::array* m = v.as_array();
                                   if (!m || m->size() != 3) return rd.fail(kk, "must be 3 rows of 3 numbers");
                                   rd.farray(x0, 0.0, 10.0)((*m)[0], kk);
                                   rd.farray(x1, 0.0, 10.0)((*m)[1], kk);
                                   rd.farray(x2, 0.0, 10.0)((*m)[2], kk);
                               }},
                          });
                          if (has_x) resp.crosstalk = {x0, x1, x2};
                          c.ring.rig.leds.push_back(led);
                          responses.push_back(resp);
                      }
                  }},
             });
         }},
        {"light", [&](const toml::node& n, const std::string& k) {
             rd.table(n, k, {{"led_power_per_ms", rd.number(c.light.led_power_per_ms, 0.0, 1e6)},
                             {"ref_distance_mm", rd.number(c.light.ref_distance_mm, 0.0, 1e7)},
                             {"ambient_diffuse", rd.number(c.light.ambient_diffuse, 0.0, 1.0)},
                             {"far_field", rd.boolean(c.light.far_field)},
                             {"low_light_gain", rd.number(c.low_light_gain, 1.0, 1000.0)},
                             {"ambient_per_ms", rd.darray(amb, 0.0, 1e6)}});
         }},
        {"sensor", [&](const toml::node& n, const std::string& k) {
             SensorModel& s = c.sensor;
             rd.table(n, k, {{"auto_exposure", rd.boolean(s.auto_exposure)},
                             {"ae_target", rd.number(s.ae_target, 1e-3, 1.0)},
                             {"ae_percentile", rd.number(s.ae_percentile, 0.0, 1.0)},
                             {"exposure_ms", rd.number(s.exposure_ms, 1e-6, 1e6)},
                             {"ae_max_exposure_ms", rd.number(s.ae_max_exposure_ms, 0.0, 1e6)},
                             {"ae_max_gain", rd.number(s.ae_max_gain, 1e-3, 1e3)},
                             {"dark_current_e_per_s", rd.number(s.dark_current_e_per_s, 0.0, 1e9)},
                             {"prnu", rd.number(s.prnu, 0.0, 0.5)},
                             {"adc_bits", rd.integer(adc_bits, 0, 16)},
                             {"tone_curve", [&](const toml::node& v, const std::string& kk) {
                                  std::string name;
                                  rd.string(name)(v, kk);
                                  if (rd.error.empty() && !parse_tone_curve(name, s.tone))
                                      rd.fail(kk, "must be \"srgb\", \"gamma\" or \"linear\"");
                                  tone_given = true;
                              }},
                             {"gamma", [&](const toml::node& v, const std::string& kk) {
                                  rd.number(s.gamma, 0.1, 10.0)(v, kk);
                                  gamma_given = true;
                              }},
                             {"analog_gain", rd.number(s.analog_gain, 1e-3, 1e3)},
                             {"full_well_e", rd.number(s.full_well_e, 1.0, 1e9)},
                             {"read_noise_e", rd.number(s.read_noise_e, 0.0, 1e6)},
                             {"black_level_dn", rd.number(s.black_level_dn, 0.0, 128.0)},
                             {"noise", rd.boolean(s.noise)},
                             {"blur_sigma_px", rd.number(s.blur_sigma_px, 0.0, 10.0)},
                             {"demosaic", rd.boolean(s.demosaic)},
                             {"white_balance", rd.darray(s.white_balance, 0.05, 20.0)},
                             {"ccm", [&](const toml::node& v, const std::string& kk) {
                                  const toml::array* m = v.as_array();
                                  if (!m || m->size() != 3) return rd.fail(kk, "must be 3 rows of 3 numbers");
                                  for (std::size_t i = 0; i < 3 && rd.error.empty(); ++i) rd.darray(s.ccm[i], -8.0, 8.0)((*m)[i], kk);
                              }},
                             {"colour_response", [&](const toml::node& v, const std::string& kk) {
                                  const toml::array* m = v.as_array();
                                  if (!m || m->size() != 3) return rd.fail(kk, "must be 3 rows of 3 numbers");
                                  for (std::size_t i = 0; i < 3 && rd.error.empty(); ++i)
                                      rd.darray(s.colour_response[i], -8.0, 8.0)((*m)[i], kk);
                                  response_given = true;
                              }},
                             {"flash_exposure_scale", rd.number(c.flash_exposure_scale, 0.0, 1000.0)},
                             {"pairs", rd.integer(pairs, 1, PairAverage::kMaxPairs)}});
         }},
        {"derived", [](const toml::node&, const std::string&) {}},
    });
    if (!rd.error.empty()) return rd.error;
    c.sensor.adc_bits = static_cast<int>(adc_bits);
    c.pairs = static_cast<int>(pairs);
    // A scene.toml from before colour_response: its ccm was the tuned camera's (the output the scene's colour).
    if (!response_given && c.sensor.ccm != SensorModel{}.ccm) {
        double det = 0.0;
        c.sensor.colour_response = colour_matrix_inverse(c.sensor.ccm, det);
        if (!(std::abs(det) > 1e-3)) return source_name + ": [sensor] ccm must be invertible (|determinant| > 0.001)";
    }
    // Files from before tone_curve existed: gamma alone says the curve (1: linear).
    if (gamma_given && !tone_given) c.sensor.tone = c.sensor.gamma == 1.0 ? ToneCurve::Linear : ToneCurve::Gamma;
    if (c.ring.rig.leds.empty()) c.ring.rig = Rig::regular(8);
    if (any_response) c.ring.response = responses;
    if (auto e = c.ring.validate(); !e.empty()) return source_name + ": [ring]: " + e;
    if (!is_scene_name(c.scene.name)) return source_name + ": scene.name: unknown scene '" + printable(c.scene.name) + "'";
    c.scene.seed = static_cast<std::uint64_t>(seed);
    c.scene.width = static_cast<int>(width);
    c.scene.height = static_cast<int>(height);
    if (auto e = check_size(c.scene.width, c.scene.height); !e.empty()) return source_name + ": [scene]: " + e;
    c.light.ambient_per_ms = amb;
    out = c;
    return {};
}

std::string load_config_file(const std::string& path, SimConfig& out) {
    std::string text;
    if (auto e = read_file_at_most(path, kMaxTomlFileBytes, "a scene file", text); !e.empty()) return e;
    return parse_config_toml(text, path, out);
}

// -------------------------------------------------------------- the files

std::string write_capture_set(const std::string& dir, const SimConfig& config, const CaptureSet& cap) {
    namespace fs = std::filesystem;
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec || !fs::is_directory(dir)) return dir + ": cannot create the output folder (" + ec.message() + ")";
    const fs::path d(dir);
    auto path = [&](const std::string& f) { return (d / f).string(); };
    auto text = [&](const std::string& f, const std::string& body) -> std::string {
        std::ofstream o(path(f));
        o << body;
        o.close();
        if (!o) return path(f) + ": cannot write";
        return {};
    };
    if (auto e = save_color_png(path("m1.png"), cap.m1); !e.empty()) return e;
    if (auto e = save_color_png(path("m2.png"), cap.m2); !e.empty()) return e;
    for (std::size_t i = 0; i < cap.flashes.size(); ++i)
        if (auto e = save_color_png(path("flash_" + std::to_string(i) + ".png"), cap.flashes[i]); !e.empty()) return e;
    if (!cap.ambient.pixels.empty())
        if (auto e = save_color_png(path("ambient.png"), cap.ambient); !e.empty()) return e;
    if (!cap.white.pixels.empty())
        if (auto e = save_color_png(path("white.png"), cap.white); !e.empty()) return e;
    if (auto e = save_gray_png(path("gt_edges.png"), cap.truth.edges.view()); !e.empty()) return e;
    if (auto e = save_gray_png(path("gt_labels.png"), cap.truth.labels.view()); !e.empty()) return e;
    for (std::size_t i = 0; i < cap.truth.shadows.size(); ++i) {
        Plane<std::uint8_t> m = cap.truth.shadows[i];
        for (int y = 0; y < m.height(); ++y)
            for (int x = 0; x < m.width(); ++x) m.at(x, y) = m.at(x, y) ? 255 : 0;
        if (auto e = save_gray_png(path("gt_shadow_" + std::to_string(i) + ".png"), m.view()); !e.empty()) return e;
    }
    RigFile rf;
    rf.name = config.rig_name;
    rf.radius_mm = cap.ring.radius_mm;
    rf.rig = cap.ring.rig;
    rf.noise = cap.noise; // the camera's noise at this render's gain, for the noise-aware two-shot
    if (auto e = text("rig.toml", rig_to_toml(rf, false)); !e.empty()) return e;
    return text("scene.toml", config_to_toml(config, &cap));
}

std::vector<SimConfig> default_suite() {
    std::vector<SimConfig> s;
    for (const SceneInfo& info : scene_catalog()) {
        if (info.from_files || info.name == "card") continue; // the card has no edges to score
        if (info.name == "bin-mixed") continue;                 // a picking scene (rfcam eval --picking)
        s.push_back(default_config(info.name, 1));
        if (info.name == "bin") s.push_back(default_config(info.name, 2));
    }
    // Low-light variants: 1/4 and 1/8 of the light, so auto exposure raises
    // the analog gain by 4 and 8.
    for (const char* name : {"bin", "shapes"})
        for (double g : {4.0, 8.0}) {
            SimConfig c = default_config(name, 1);
            c.low_light_gain = g;
            s.push_back(c);
        }
    if (!found_data_dir().empty()) {
        s.push_back(default_config("cones", 1));
        s.push_back(default_config("teddy", 1));
    }
    SimConfig feris = default_config("shapes", 1);
    feris.ring = RingModel::feris_rgb();
    feris.rig_name = "rgb-3";
    s.push_back(feris);
    return s;
}

} // namespace rfcam::sim
