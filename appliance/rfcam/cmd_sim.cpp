// SPDX-License-Identifier: MIT
// `rfcam sim`: the virtual rig on the command line (render a scene's images and ground truth, list scenes).
#include "commands.hpp"
#include "rfcam/rig/capture.hpp"
#include "rig_file.hpp"

#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <memory>
#include <string>

namespace rfcam::cli {

namespace {

struct SimOptions {
    std::string scene, size, out, from, rig_file, data_dir, tone;
    std::uint64_t seed = 1;
    int leds = 8;
    double radius_mm = 30.0, led_spread = 0.0, ambient = 1.0, gamma = 2.2, exposure_ms = 0.0, low_light = 1.0;
    bool no_noise = false, demosaic = false;
    std::string isp = "none"; // SensorModel's ISP colour processing (sim::apply_isp_colour())
    // Which flags were given (CLI11 counts), filled in before run_render.
    bool has_scene = false, has_seed = false, has_size = false, has_leds = false, has_rig_file = false,
         has_radius = false, has_gamma = false;
};

int fail(const std::string& message, int code = kBadInput) {
    std::fprintf(stderr, "rfcam sim render: %s\n", message.c_str());
    return code;
}

bool parse_size(const std::string& text, int& w, int& h) {
    const auto x = text.find_first_of("xX");
    if (x == std::string::npos) return false;
    const char* b = text.data();
    const auto r1 = std::from_chars(b, b + x, w);
    const auto r2 = std::from_chars(b + x + 1, b + text.size(), h);
    return r1.ec == std::errc{} && r1.ptr == b + x && r2.ec == std::errc{} && r2.ptr == b + text.size();
}

int run_render(const SimOptions& o) {
    using namespace rfcam::sim;
    SimConfig cfg;
    if (!o.from.empty()) {
        if (o.has_scene || o.has_seed || o.has_size || o.has_leds || o.has_rig_file || o.has_radius)
            return fail("--from takes every parameter from " + o.from +
                        "; do not combine it with --scene, --seed, --size, --leds, --rig-file or --radius-mm");
        if (auto e = load_config_file(o.from, cfg); !e.empty()) return fail(e);
    } else {
        if (o.scene.empty()) return fail("--scene is required (or --from scene.toml); see `rfcam sim list`");
        if (!is_scene_name(o.scene)) {
            std::string names;
            for (const SceneInfo& s : scene_catalog()) names += (names.empty() ? "" : ", ") + std::string(s.name);
            return fail("--scene: unknown scene '" + o.scene + "' (" + names + ")");
        }
        if (o.seed > static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max()))
            return fail("--seed: must be 0 .. 9223372036854775807");
        if (o.has_leds && o.has_rig_file) return fail("--leds and --rig-file both set the LEDs; give one");
        if (o.leds < 2 || o.leds > 64) return fail("--leds: must be 2 .. 64, got " + std::to_string(o.leds));
        if (!(o.radius_mm >= 1.0 && o.radius_mm <= 1000.0)) return fail("--radius-mm: must be 1 .. 1000");
        cfg = default_config(o.scene, o.seed, o.leds);
        cfg.ring.radius_mm = o.radius_mm;
        if (o.has_size) {
            int w = 0, h = 0;
            if (!parse_size(o.size, w, h)) return fail("--size: expected WxH such as 640x480, got '" + o.size + "'");
            if (auto e = check_size(w, h); !e.empty()) return fail("--size: " + e);
            cfg.scene.width = w, cfg.scene.height = h, cfg.scene.size_given = true;
        }
        if (o.has_rig_file) {
            RigFile rf;
            if (auto e = load_rig_file(o.rig_file, rf); !e.empty()) return fail(e);
            cfg.ring.rig = rf.rig;
            if (rf.radius_mm && !o.has_radius) cfg.ring.radius_mm = *rf.radius_mm;
            cfg.rig_name = rf.name.empty() ? "custom" : rf.name;
        }
        if (!(o.led_spread >= 0.0 && o.led_spread <= 0.5)) return fail("--led-spread: must be 0 .. 0.5");
        if (!(o.ambient >= 0.0 && o.ambient <= 100.0)) return fail("--ambient: must be 0 .. 100");
        if (!(o.gamma >= 0.1 && o.gamma <= 10.0)) return fail("--gamma: must be 0.1 .. 10");
        if (!(o.exposure_ms >= 0.0 && o.exposure_ms <= 1e5)) return fail("--exposure-ms: must be 0 .. 100000");
        cfg.led_spread = o.led_spread;
        for (double& a : cfg.light.ambient_per_ms) a *= o.ambient;
        if (!(o.low_light >= 1.0 && o.low_light <= 1000.0)) return fail("--low-light: must be 1 .. 1000");
        cfg.low_light_gain = o.low_light;
        if (!o.tone.empty()) {
            if (!sim::parse_tone_curve(o.tone, cfg.sensor.tone)) return fail("--tone: must be srgb, gamma or linear");
        } else if (o.has_gamma) {
            cfg.sensor.tone = o.gamma == 1.0 ? sim::ToneCurve::Linear : sim::ToneCurve::Gamma;
        }
        cfg.sensor.gamma = o.gamma;
        cfg.sensor.noise = !o.no_noise;
        if (o.demosaic) cfg.sensor.demosaic = true;
        if (auto err = sim::apply_isp_colour(o.isp, cfg.sensor); !err.empty()) return fail("--isp: " + err);
        if (o.exposure_ms > 0.0) cfg.sensor.auto_exposure = false, cfg.sensor.exposure_ms = o.exposure_ms;
        cfg.scene.data_dir = o.data_dir;
    }
    if (cfg.scene.name == "cones" || cfg.scene.name == "teddy") {
        if (cfg.scene.data_dir.empty() && found_data_dir().empty())
            return fail("scene '" + cfg.scene.name +
                        "': Middlebury data not found; pass --data-dir DIR (holding cones/ and teddy/) or set "
                        "RFCAM_MIDDLEBURY_DIR");
    }
    // Check the output folder before spending time on the render.
    std::error_code ec;
    std::filesystem::create_directories(o.out, ec);
    if (ec || !std::filesystem::is_directory(o.out))
        return fail(o.out + ": cannot create the output folder" + (ec ? " (" + ec.message() + ")" : ""));

    const auto t0 = std::chrono::steady_clock::now();
    CaptureSet cap;
    if (auto e = render_capture_set(cfg, cap); !e.empty()) {
        // Missing or bad files of a file scene are bad input; anything else is a failure.
        const bool input = e.find(".png") != std::string::npos || e.find(".txt") != std::string::npos;
        return fail(e, input ? kBadInput : kFailure);
    }
    if (auto e = write_capture_set(o.out, cfg, cap); !e.empty()) return fail(e, kBadInput);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    int edges = 0;
    for (int y = 0; y < cap.truth.edges.height(); ++y)
        for (int x = 0; x < cap.truth.edges.width(); ++x) edges += cap.truth.edges.at(x, y) != 0;
    std::printf("rfcam sim render: %s seed %llu %dx%d, %d LEDs, exposure %.2f ms, %d edge pixels -> %s (%.0f ms)\n",
                cfg.scene.name.c_str(), static_cast<unsigned long long>(cfg.scene.seed), cap.scene.width(),
                cap.scene.height(), cap.ring.rig.size(), cap.exposure_ms, edges, o.out.c_str(), ms);
    return kOk;
}

} // namespace

void register_sim(CLI::App& app, int& exit_code) {
    CLI::App* sim = app.add_subcommand("sim", "Virtual rig: render scenes with the LED ring and sensor model");
    sim->require_subcommand(1);

    auto opts = std::make_shared<SimOptions>();
    CLI::App* render = sim->add_subcommand(
        "render", "Render M1, M2, flashes, ambient, white and the ground truth of a scene into a folder");
    auto* scene = render->add_option("--scene", opts->scene, "Scene name (see `rfcam sim list`)");
    auto* seed = render->add_option("--seed", opts->seed, "Scene and noise seed (default 1)");
    auto* size = render->add_option("--size", opts->size, "Image size WxH (default 640x480; cones/teddy: native)");
    auto* leds = render->add_option("--leds", opts->leds, "Number of LEDs of a regular ring (default 8)");
    auto* rig = render->add_option("--rig-file", opts->rig_file, "Render with this rig file's LEDs (e.g. an RGB rig)");
    auto* radius = render->add_option("--radius-mm", opts->radius_mm, "Ring radius in mm (default 30)");
    render->add_option("--led-spread", opts->led_spread, "Non-ideal LED responses: gain spread, e.g. 0.1 (default 0)");
    render->add_option("--ambient", opts->ambient, "Ambient light, times the default (default 1; 0 for none)");
    render->add_option("--tone", opts->tone, "The camera's tone curve: srgb (default), gamma or linear");
    auto* gamma = render->add_option("--gamma", opts->gamma, "Output gamma: implies --tone gamma (1: linear)");
    render->add_option("--low-light", opts->low_light,
                       "Low-light variant: 1/G of the light, so auto exposure raises the gain by G (default 1)");
    render->add_option("--exposure-ms", opts->exposure_ms, "Fixed exposure in ms (default: auto exposure)");
    render->add_flag("--no-noise", opts->no_noise, "Render without sensor noise");
    render->add_flag("--demosaic", opts->demosaic,
                     "An RGGB colour filter array and a bilinear demosaic (noise correlated between neighbours)");
    render->add_option("--isp", opts->isp,
                       "A real sensor's colour filters and the ISP's colour processing: imx296 (the Raspberry Pi IMX296 "
                       "tuning's sensor, white-balance gains and colour matrix), imx296-identity (the same with the identity "
                       "matrix rfcamd asks for), imx296-filters (the sensor's overlapping filters alone) or none (default)");
    render->add_option("--data-dir", opts->data_dir,
                       "Folder holding Middlebury cones/ and teddy/ (default: $RFCAM_MIDDLEBURY_DIR or ../shared/data/middlebury)");
    render->add_option("--from", opts->from, "Re-render from a scene.toml written by an earlier render");
    render->add_option("--out", opts->out, "Output folder (created if missing)")->required();
    render->callback([opts, scene, seed, size, leds, rig, radius, gamma, &exit_code] {
        opts->has_scene = scene->count() > 0;
        opts->has_gamma = gamma->count() > 0;
        opts->has_seed = seed->count() > 0;
        opts->has_size = size->count() > 0;
        opts->has_leds = leds->count() > 0;
        opts->has_rig_file = rig->count() > 0;
        opts->has_radius = radius->count() > 0;
        exit_code = run_render(*opts);
    });

    CLI::App* list = sim->add_subcommand("list", "List the scenes of the virtual rig");
    list->callback([&exit_code] {
        for (const sim::SceneInfo& s : sim::scene_catalog())
            std::printf("%-10s %s\n", std::string(s.name).c_str(), std::string(s.description).c_str());
        exit_code = kOk;
    });
}

} // namespace rfcam::cli
