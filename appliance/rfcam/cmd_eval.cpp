// SPDX-License-Identifier: MIT
// `rfcam eval`: every method on a suite of virtual-rig scenes, scored against ground truth.
#include "commands.hpp"
#include "eval.hpp"
#include "picking_eval.hpp"
#include "rfcam/pipeline/average.hpp"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <memory>

namespace rfcam::cli {

namespace {

struct EvalOptions {
    std::string suite = "default", methods = "all", out;
    double low_light = 1.0; // every scene at least at this analog gain (SimConfig::low_light_gain)
    bool demosaic = false;  // every scene through an RGGB mosaic and a bilinear demosaic (SensorModel::demosaic)
    std::string isp = "none"; // every scene through this ISP colour processing (sim::apply_isp_colour())
    bool keep_ccm = false;  // a colour matrix left in the frames (eval::run's unmix_colour off)
    int pairs = 1;          // M1 and M2 each the mean of this many frames of the still scene (SimConfig::pairs)
    bool reference = false; // every method on the scalar reference extractors (eval::run's impl)
    bool picking = false; // rfcam eval --picking: bin picking (picking_eval.hpp)
    int seeds = 20, first_seed = 1;
    double min_score = pose::MatchParams{}.min_score;
    bool no_floor = false;
    bool no_shading = false;
    std::string picking_scene = "bin", size = "1024x768", variants;
};

int run_eval(const EvalOptions& o) {
    std::vector<sim::SimConfig> suite;
    if (auto err = eval::make_suite(o.suite, suite); !err.empty()) {
        std::fprintf(stderr, "rfcam eval: --suite: %s\n", err.c_str());
        return kBadInput;
    }
    for (auto& cfg : suite) {
        cfg.low_light_gain = std::max(cfg.low_light_gain, o.low_light);
        if (o.demosaic) cfg.sensor.demosaic = true;
        if (auto err = sim::apply_isp_colour(o.isp, cfg.sensor); !err.empty()) {
            std::fprintf(stderr, "rfcam eval: --isp: %s\n", err.c_str());
            return kBadInput;
        }
        cfg.pairs = o.pairs;
    }
    std::vector<eval::MethodSpec> methods;
    if (auto err = eval::parse_methods(o.methods, methods); !err.empty()) {
        std::fprintf(stderr, "rfcam eval: --methods: %s\n", err.c_str());
        return kBadInput;
    }
    eval::Report report;
    const std::string err = eval::run(suite, methods, o.out, report, [](const std::string& line) {
        std::fprintf(stderr, "%s\n", line.c_str());
    }, !o.keep_ccm, o.reference ? Implementation::Reference : Implementation::Fast);
    if (!err.empty()) {
        std::fprintf(stderr, "rfcam eval: %s\n", err.c_str());
        return err.find("cannot create") != std::string::npos ? kBadInput : kFailure;
    }
    for (auto [name, text] : {std::pair{"/report.md", eval::to_markdown(report)}, std::pair{"/report.json", eval::to_json(report)}}) {
        std::ofstream f(o.out + name);
        f << text;
        if (!f) {
            std::fprintf(stderr, "rfcam eval: %s%s: write error\n", o.out.c_str(), name);
            return kFailure;
        }
    }
    std::fprintf(stderr, "rfcam eval: %zu scenes in %.1f s -> %s/report.md\n", report.scenes.size(), report.seconds,
                 o.out.c_str());
    return kOk;
}

} // namespace

void register_eval(CLI::App& app, int& exit_code) {
    auto opts = std::make_shared<EvalOptions>();
    CLI::App* cmd = app.add_subcommand("eval", "Score every method on a suite of virtual-rig scenes");
    cmd->add_option("--suite", opts->suite, "default or quick")->capture_default_str();
    cmd->add_option("--methods", opts->methods,
                    "all, or a comma-separated list of two-shot, two-shot-estimated (the noise curve estimated from M1 and M2), "
                    "two-shot-paper, two-shot-hexagon, two-shot-normalized, single-shot, conventional, feris, canny; and, "
                    "not in all, two-shot-default-noise (the default sensor's noise curve)")
        ->capture_default_str();
    cmd->add_option("--out", opts->out, "Output folder (report.md, report.json, one montage per scene)")->required();
    cmd->add_option("--low-light", opts->low_light,
                    "Every scene at least at this analog gain: 1/G of the light, auto exposure raising the gain")
        ->check(CLI::Range(1.0, 16.0))
        ->capture_default_str();
    cmd->add_flag("--demosaic", opts->demosaic,
                  "Every scene through an RGGB colour filter array and a bilinear demosaic (noise correlated between neighbours)");
    cmd->add_option("--isp", opts->isp,
                    "Every scene through a real sensor's colour filters and an ISP's colour processing: imx296 (the "
                    "Raspberry Pi IMX296 tuning's sensor, white-balance gains and colour matrix: the raw channels' noise "
                    "amplified and mixed between channels; taken out again unless --keep-ccm), imx296-identity (the same "
                    "with the identity matrix rfcamd asks the camera for: the white-balanced raw), imx296-filters (the "
                    "sensor's overlapping colour filters alone, gains 1: the ring's white balanced by its LEDs) or none")
        ->capture_default_str();
    cmd->add_flag("--keep-ccm", opts->keep_ccm,
                  "With --isp imx296: leave the colour matrix in the frames (a camera that reports none); by default it is "
                  "taken out before the methods, as rfcamd does with the matrix the camera reports");
    cmd->add_option("--pairs", opts->pairs,
                    "M1 and M2 of every scene each the mean of K frames of the still scene (rfcamd's average_pairs); "
                    "the conventional method keeps its one frame per LED")
        ->check(CLI::Range(1, PairAverage::kMaxPairs))
        ->capture_default_str();
    cmd->add_flag("--reference", opts->reference,
                  "Run every method on the scalar reference extractors (the specification); by default the fast path "
                  "rfcamd runs, where it implements the method (the same edges bit for bit; report.json: implementation)");
    cmd->add_flag("--picking", opts->picking, "Bin picking instead: part poses on seeded bins (picking.md, picking.json)");
    cmd->add_option("--seeds", opts->seeds, "--picking: number of seeded bin scenes")->capture_default_str();
    cmd->add_option("--scene", opts->picking_scene, "--picking: bin or bin-mixed")->capture_default_str();
    cmd->add_option("--size", opts->size, "--picking: WxH")->capture_default_str();
    cmd->add_option("--first-seed", opts->first_seed, "--picking: the first seed")->capture_default_str();
    cmd->add_option("--variants", opts->variants,
                    "--picking: comma-separated rows to run (two-shot/directed, two-shot/plain, conventional/directed, "
                    "canny/plain; default all)");
    cmd->add_option("--min-score", opts->min_score, "--picking: detections scoring below are dropped (0..1)")
        ->check(CLI::Range(0.0, 1.0))
        ->capture_default_str();
    cmd->add_flag("--no-floor", opts->no_floor, "--picking: do not tell the matcher where the bin's floor is");
    cmd->add_flag("--no-shading", opts->no_shading, "--picking: no shading check (the lowest outline cost always)");
    cmd->callback([opts, &exit_code] {
        if (!opts->picking) {
            exit_code = run_eval(*opts);
            return;
        }
        eval::PickingOptions o;
        o.scene = opts->picking_scene;
        o.seeds = opts->seeds;
        o.first_seed = opts->first_seed;
        o.min_score = opts->min_score;
        o.use_floor = !opts->no_floor;
        o.use_shading = !opts->no_shading;
        o.pairs = opts->pairs;
        o.out_dir = opts->out;
        exit_code = eval::picking_command(o, opts->size, opts->variants);
    });
}

} // namespace rfcam::cli
