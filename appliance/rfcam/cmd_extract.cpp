// SPDX-License-Identifier: MIT
// `rfcam extract`: depth edges from image files with any method.
#include "commands.hpp"
#include "edge_vis.hpp"
#include "image_io.hpp"
#include "rfcam/pipeline/canny.hpp"
#include "rfcam/pipeline/colour_matrix.hpp"
#include "rig_file.hpp"

#include <cstdio>
#include <fstream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace rfcam::cli {

namespace {

struct ExtractOptions {
    std::string rig, method, m1, m2, white, ambient, out, vis, confidence, noise = "auto", noise_out;
    std::string ccm, tone; // the camera's colour matrix (nine numbers) and its tone curve (srgb by default)
    double gamma = 2.2;
    std::vector<std::string> flashes;
    bool reference = false; // the scalar reference extractor instead of the fast path
};

int fail(const std::string& message) {
    std::fprintf(stderr, "rfcam extract: %s\n", message.c_str());
    return kBadInput;
}

/// Loads one input image and checks its size against the first one loaded.
std::string load_input(const std::string& path, ColorImage& img, std::optional<std::pair<int, int>>& size,
                       std::string& first) {
    if (auto err = load_color_image(path, img); !err.empty()) return err;
    if (!size) {
        size = {img.width, img.height};
        first = path;
    } else if (size->first != img.width || size->second != img.height) {
        return path + ": size " + std::to_string(img.width) + "x" + std::to_string(img.height) +
               " differs from " + first + " (" + std::to_string(size->first) + "x" +
               std::to_string(size->second) + ")";
    }
    return {};
}

int run_extract(const ExtractOptions& o) {
    Method method;
    if (!parse_method(o.method, method))
        return fail("--method: unknown method '" + o.method + "' (" + method_names() + ")");

    // Which inputs each method takes; anything else given is a mistake worth naming.
    const bool wants_m1 = method != Method::Conventional;
    const bool wants_m2 = is_two_shot(method);
    const bool wants_white = method == Method::Feris;
    const bool wants_flash = method == Method::Conventional;
    auto unused = [&](bool given, bool wanted, const char* flag) -> std::string {
        if (given && !wanted) return std::string(flag) + " is not used by --method " + o.method;
        return {};
    };
    for (auto err : {unused(!o.m1.empty(), wants_m1, "--m1"), unused(!o.m2.empty(), wants_m2, "--m2"),
                     unused(!o.white.empty(), wants_white, "--white"),
                     unused(!o.flashes.empty(), wants_flash, "--flash"),
                     unused(!o.ambient.empty(), wants_flash, "--ambient")})
        if (!err.empty()) return fail(err);
    if (wants_m1 && o.m1.empty()) return fail("--method " + o.method + " needs --m1");
    if (wants_m2 && o.m2.empty()) return fail("--method " + o.method + " needs --m2");
    if (wants_white && o.white.empty()) return fail("--method feris needs --white");
    if (wants_flash && o.flashes.empty()) return fail("--method conventional needs --flash images");
    if (method != Method::Canny && o.rig.empty()) return fail("--method " + o.method + " needs --rig");
    if (o.noise != "auto" && o.noise != "rig" && o.noise != "estimate")
        return fail("--noise: unknown source '" + o.noise + "' (auto, rig or estimate)");
    const bool noise_aware = method == Method::TwoShot;
    if (!noise_aware && (o.noise != "auto" || !o.noise_out.empty()))
        return fail(std::string(o.noise != "auto" ? "--noise" : "--noise-out") + " is not used by --method " + o.method);

    ColourUnmixer unmixer; // --ccm: the camera's colour matrix, taken out of every image
    if (!o.ccm.empty()) {
        CameraColour colour;
        if (auto err = parse_colour_matrix(o.ccm, colour.ccm); !err.empty()) return fail("--ccm: " + err);
        if (!o.tone.empty() && !parse_output_tone(o.tone, colour.tone))
            return fail("--tone: unknown tone curve '" + o.tone + "' (srgb, gamma or linear)");
        colour.gamma = o.gamma;
        if (auto err = unmixer.configure(colour); !err.empty()) return fail("--ccm: " + err);
    } else if (!o.tone.empty()) {
        return fail("--tone is used only with --ccm");
    }

    RigFile rig;
    if (!o.rig.empty())
        if (auto err = load_rig_file(o.rig, rig); !err.empty()) return fail(err);
    if (wants_flash && static_cast<int>(o.flashes.size()) != rig.rig.size())
        return fail(o.rig + ": the rig has " + std::to_string(rig.rig.size()) + " LEDs but " +
                    std::to_string(o.flashes.size()) + " --flash images were given");

    std::optional<std::pair<int, int>> size;
    std::string first;
    ColorImage m1, m2, white, ambient;
    std::vector<ColorImage> flashes(o.flashes.size());
    Frames frames;
    auto load = [&](const std::string& path, ColorImage& img, ColorView& view) -> std::string {
        if (path.empty()) return {};
        if (auto err = load_input(path, img, size, first); !err.empty()) return err;
        view = img.view();
        return {};
    };
    frames.flashes.resize(o.flashes.size());
    for (std::size_t i = 0; i < o.flashes.size(); ++i)
        if (auto err = load(o.flashes[i], flashes[i], frames.flashes[i]); !err.empty()) return fail(err);
    for (auto err : {load(o.m1, m1, frames.m1), load(o.m2, m2, frames.m2), load(o.white, white, frames.white),
                     load(o.ambient, ambient, frames.ambient)})
        if (!err.empty()) return fail(err);
    // The camera's colour matrix out of every image, in place, before anything reads them (the noise estimate
    // too); the frames' views stay valid.
    if (unmixer.active()) {
        for (ColorImage* img : {&m1, &m2, &white, &ambient}) unmixer.apply(*img);
        for (ColorImage& f : flashes) unmixer.apply(f);
    }

    // The noise-aware method's noise curve: the rig file's [noise] (a calibration's), else the frames' own
    // estimate, else the default sensor's.
    NoiseCurve noise = rig.noise;
    std::string source = rig.noise.empty() ? "the default sensor's" : "from " + o.rig;
    if (noise_aware && (o.noise == "estimate" || (o.noise == "auto" && rig.noise.empty()))) {
        std::string why;
        NoiseCurve est = estimate_noise_curve(frames.m1, frames.m2, why);
        if (!est.empty()) {
            noise = std::move(est);
            source = "estimated from " + o.m1 + " and " + o.m2;
            rig.params.two_shot.noise = NoiseModel::fit(noise);
        } else if (o.noise == "estimate") {
            return fail("--noise estimate: " + o.m1 + ", " + o.m2 + ": " + why);
        } else {
            std::fprintf(stderr, "rfcam extract: %s, %s: %s; the default sensor's noise curve instead\n", o.m1.c_str(),
                         o.m2.c_str(), why.c_str());
            noise = NoiseCurve::default_sensor();
            source = "the default sensor's";
        }
    } else if (noise_aware && noise.empty()) {
        noise = NoiseCurve::default_sensor();
    }
    if (!o.noise_out.empty()) {
        std::ofstream f(o.noise_out);
        f << "# The noise curve `rfcam extract` used (sigma of the 8-bit code at each mean level, per channel):\n"
          << "# " << source << ". A rig file takes it as its [noise] table.\n"
          << noise_to_toml(noise);
        if (!f.good()) return fail(o.noise_out + ": cannot write");
    }

    std::string error;
    std::unique_ptr<Extractor> ex = make_extractor(method, rig.rig, rig.params, error,
                                                   o.reference ? Implementation::Reference : Implementation::Fast);
    if (!ex) return fail((o.rig.empty() ? std::string("rig") : o.rig) + ": " + error);
    EdgeMap edges;
    if (auto err = ex->extract(frames, edges); !err.empty()) return fail(err);

    if (auto err = save_gray_png(o.out, edges.labels.view()); !err.empty()) return fail(err);
    if (!o.vis.empty()) {
        const ColorView bg = !frames.m1.empty() ? frames.m1 : frames.flashes.front();
        if (auto err = save_color_png(o.vis, render_edges(bg, edges.labels.view(), rig.rig)); !err.empty())
            return fail(err);
    }
    if (!o.confidence.empty()) {
        const float full = method == Method::TwoShotPaper ? 2.0f : 1.0f;
        const auto gray = confidence_to_gray(edges.confidence.view(), full);
        if (auto err = save_gray_png(o.confidence, gray.view()); !err.empty()) return fail(err);
    }
    return kOk;
}

} // namespace

void register_extract(CLI::App& app, int& exit_code) {
    auto opts = std::make_shared<ExtractOptions>();
    CLI::App* cmd = app.add_subcommand("extract", "Extract depth edges from image files");
    cmd->add_option("--rig", opts->rig, "Rig file (TOML: [[led]] angle_deg, hue_deg; optional [extractor])");
    cmd->add_option("--method", opts->method, "two-shot (noise-aware, the default of rfcamd), two-shot-paper (Equation 1 as the paper has it), "
                   "single-shot, conventional, feris or canny")->required();
    cmd->add_option("--m1", opts->m1, "M1: flash with hues H (feris: the RGB flash image)");
    cmd->add_option("--m2", opts->m2, "M2: flash with hues H-bar (two-shot, two-shot-paper)");
    cmd->add_option("--flash", opts->flashes, "Flash image of one LED in white, in LED order (conventional)")
        ->take_all();
    cmd->add_option("--ambient", opts->ambient, "Ambient image, no LED on (conventional, optional)");
    cmd->add_option("--white", opts->white, "All LEDs white (feris)");
    cmd->add_option("--out", opts->out, "Output label map PNG: 0 none, k = LED k-1 (canny: 255)")->required();
    cmd->add_option("--vis", opts->vis, "Also write a color picture of the edges on the dimmed M1");
    cmd->add_option("--confidence", opts->confidence, "Also write the shadow confidence map as 8-bit PNG");
    cmd->add_option("--noise", opts->noise,
                    "two-shot: the sensor noise curve: auto (the rig file's [noise], else estimated from M1 and M2), "
                    "rig (the rig file's, else the default sensor's) or estimate (from M1 and M2)")
        ->capture_default_str();
    cmd->add_option("--ccm", opts->ccm,
                    "The colour matrix the camera applied (nine numbers, row-major, comma-separated, as libcamera's "
                    "ColourCorrectionMatrix metadata reports it): taken out of every image before the extractor, so each "
                    "channel's noise is its own again");
    cmd->add_option("--tone", opts->tone, "With --ccm: the tone curve the frames were encoded with (srgb, the default; gamma; linear)");
    cmd->add_option("--gamma", opts->gamma, "With --ccm --tone gamma: its exponent")->check(CLI::Range(0.1, 10.0))->capture_default_str();
    cmd->add_option("--noise-out", opts->noise_out, "two-shot: also write the noise curve used, as a [noise] table");
    cmd->add_flag("--reference", opts->reference,
                  "Run the scalar reference extractor (the specification) instead of the fast path rfcamd runs "
                  "(two-shot; two-shot-paper and single-shot with hs_plane = \"hexagon\"): the same edges, bit for bit, slower");
    cmd->callback([opts, &exit_code] { exit_code = run_extract(*opts); });
}

} // namespace rfcam::cli
