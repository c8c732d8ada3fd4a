// SPDX-License-Identifier: MIT
// The evaluation harness: suite rendering, per-method scoring, report and montage writing.
#include "eval.hpp"

#include "edge_vis.hpp"
#include "image_io.hpp"
#include "rfcam/pipeline/canny.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include <nlohmann/json.hpp>

namespace rfcam::eval {

namespace {

std::string scene_id(const sim::SimConfig& c) {
    std::string id = c.scene.name;
    if (c.scene.seed != 1) id += "-s" + std::to_string(c.scene.seed);
    if (c.low_light_gain > 1.0) id += "-g" + std::to_string(static_cast<int>(c.low_light_gain + 0.5));
    if (c.ring.rig.size() != 8) id += "-" + (c.rig_name.empty() ? std::to_string(c.ring.rig.size()) : c.rig_name);
    return id;
}

/// Feris' inputs exist only for an RGB rig (3 LEDs with hues 0, 120, 240).
bool applies(const MethodSpec& m, const Rig& rig) {
    if (m.method != Method::Feris) return true;
    std::string err;
    return make_reference_extractor(Method::Feris, rig, ExtractorParams{}, err) != nullptr;
}

/// Pastes `img` into the montage at tile (col, row) with a caption.
void paste(cv::Mat& canvas, const ColorImage& img, int col, int row, const std::string& caption) {
    const cv::Mat rgb(img.height, img.width, CV_8UC3, const_cast<std::uint8_t*>(img.pixels.data()));
    cv::Mat roi = canvas(cv::Rect(col * img.width, row * (img.height + 24), img.width, img.height + 24));
    roi.setTo(cv::Scalar(255, 255, 255));
    rgb.copyTo(roi(cv::Rect(0, 24, img.width, img.height)));
    cv::putText(roi, caption, {6, 17}, cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

ColorImage gray_to_color(ConstFloatView plane, float full_scale) {
    const auto g = confidence_to_gray(plane, full_scale);
    ColorImage c(g.width(), g.height());
    for (int y = 0; y < g.height(); ++y)
        for (int x = 0; x < g.width(); ++x) {
            std::uint8_t* p = c.at(x, y);
            p[0] = p[1] = p[2] = g.at(x, y);
        }
    return c;
}

std::string fmt(double v, int digits = 3) {
    char b[32];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

} // namespace

std::vector<MethodSpec> all_methods() {
    return {{"two-shot", Method::TwoShot, HsPlane::Hexagon},
            {"two-shot-estimated", Method::TwoShot, HsPlane::Hexagon, false, MethodSpec::Noise::Estimated},
            {"two-shot-paper", Method::TwoShotPaper, HsPlane::Hsv},
            {"two-shot-hexagon", Method::TwoShotPaper, HsPlane::Hexagon},
            {"two-shot-normalized", Method::TwoShotPaper, HsPlane::Hsv, true},
            {"single-shot", Method::SingleShot, HsPlane::Hsv},
            {"conventional", Method::Conventional, HsPlane::Hsv},
            {"feris", Method::Feris, HsPlane::Hsv},
            {"canny", Method::Canny, HsPlane::Hsv}};
}

std::vector<MethodSpec> extra_methods() {
    return {{"two-shot-default-noise", Method::TwoShot, HsPlane::Hexagon, false, MethodSpec::Noise::DefaultSensor}};
}

std::string parse_methods(const std::string& list, std::vector<MethodSpec>& out) {
    out.clear();
    auto all = all_methods();
    if (list == "all") return out = all, std::string{};
    for (auto& m : extra_methods()) all.push_back(m);
    std::stringstream ss(list);
    std::string name;
    while (std::getline(ss, name, ',')) {
        auto it = std::find_if(all.begin(), all.end(), [&](const MethodSpec& m) { return m.name == name; });
        if (it == all.end()) {
            std::string names;
            for (const auto& m : all) names += (names.empty() ? "" : ", ") + m.name;
            return "unknown method '" + name + "' (all, " + names + ")";
        }
        out.push_back(*it);
    }
    if (out.empty()) return "no methods given";
    return {};
}

std::string make_suite(const std::string& name, std::vector<sim::SimConfig>& out) {
    out.clear();
    if (name == "default") {
        out = sim::default_suite();
        return {};
    }
    if (name == "quick") {
        for (const char* s : {"shapes", "bin", "print"}) {
            sim::SimConfig c = sim::default_config(s, 1);
            c.scene.width = 320;
            c.scene.height = 240;
            c.scene.size_given = true;
            out.push_back(c);
        }
        sim::SimConfig f = sim::default_config("shapes", 1);
        f.scene.width = 320;
        f.scene.height = 240;
        f.scene.size_given = true;
        f.ring = sim::RingModel::feris_rgb();
        f.rig_name = "rgb-3";
        out.push_back(f);
        return {};
    }
    return "unknown suite '" + name + "' (default, quick)";
}

std::string run(const std::vector<sim::SimConfig>& suite, const std::vector<MethodSpec>& methods,
                const std::string& out_dir, Report& report, const Progress& progress, bool unmix_colour,
                Implementation impl) {
    const auto t0 = std::chrono::steady_clock::now();
    std::error_code ec;
    std::filesystem::create_directories(out_dir, ec);
    if (ec) return out_dir + ": cannot create (" + ec.message() + ")";
    report = {};
    for (const auto& m : methods) report.methods.push_back(m.name);
    sim::VirtualRig rig;
    int index = 0;
    for (const sim::SimConfig& cfg : suite) {
        ++index;
        const std::string id = scene_id(cfg);
        sim::CaptureSet cap;
        sim::CaptureOptions options;
        options.unmix_colour = unmix_colour;
        if (auto err = sim::render_capture_set(cfg, rig, cap, options); !err.empty()) return id + ": " + err;
        const Frames frames = cap.frames();
        const Rig& ring = cap.ring.rig;
        SceneOutcome so;
        so.scene = id;
        so.width = cap.m1.width;
        so.height = cap.m1.height;
        so.leds = ring.size();
        // The ring's chroma in the frames the methods get: without the matrix where it was taken out.
        so.sensor = {cap.exposure_ms, cap.analog_gain, cfg.sensor, cfg.pairs, cap.unmixed,
                     static_cast<float>(sim::ring_chroma(cap.ring, cap.unmixed ? cfg.sensor.without_matrix() : cfg.sensor))};
        std::vector<std::pair<std::string, ColorImage>> tiles;
        tiles.emplace_back("M1", cap.m1);
        tiles.emplace_back("M2", cap.m2);
        tiles.emplace_back("ground truth", render_edges(cap.m1.view(), cap.truth.labels.view(), ring));
        std::string line = "[" + std::to_string(index) + "/" + std::to_string(suite.size()) + "] " + id + ":";
        for (const MethodSpec& m : methods) {
            Result r;
            r.scene = id;
            r.method = m.name;
            if (applies(m, ring)) {
                ExtractorParams p;
                p.two_shot_paper.hs_plane = m.hs_plane;
                p.single_shot.hs_plane = m.hs_plane;
                p.two_shot_paper.normalize = m.normalize;
                // The camera's own noise curve, as a calibration measures it, or the frames' own estimate.
                p.two_shot.noise = NoiseModel::fit(cap.noise);
                // The ring's chroma as this camera sees it, as a colour calibration measures it.
                p.two_shot.ring_chroma = so.sensor.ring_chroma;
                if (m.noise == MethodSpec::Noise::Estimated) {
                    std::string why;
                    const NoiseCurve est = estimate_noise_curve(cap.m1.view(), cap.m2.view(), why);
                    if (est.empty()) return id + ": " + m.name + ": " + why;
                    p.two_shot.noise = NoiseModel::fit(est);
                } else if (m.noise == MethodSpec::Noise::DefaultSensor) {
                    p.two_shot.noise = NoiseModel::fit(NoiseCurve::default_sensor());
                }
                std::string err;
                auto ex = make_extractor(m.method, ring, p, err, impl);
                if (!ex) return id + ": " + m.name + ": " + err;
                r.implementation = ex->implementation();
                EdgeMap e;
                const auto a = std::chrono::steady_clock::now();
                if (auto xerr = ex->extract(frames, e); !xerr.empty()) return id + ": " + m.name + ": " + xerr;
                r.ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
                r.ran = true;
                r.score = score_edges(e.labels.view(), cap.truth.edges.view(), cap.truth.labels.view(), ring.size(), 2.0,
                                      true, cap.truth.shadow_width_px.view());
                if (m.name == "two-shot") tiles.emplace_back("two-shot confidence", gray_to_color(e.confidence.view(), 1.0f));
                tiles.emplace_back(m.name + "  F1 " + fmt(r.score.f1, 2), render_edges(cap.m1.view(), e.labels.view(), ring));
                line += " " + m.name + " " + fmt(r.score.f1, 2);
            }
            so.results.push_back(r);
        }
        // Montage: four tiles a row.
        const int cols = 4, rows = static_cast<int>((tiles.size() + cols - 1) / cols);
        cv::Mat canvas(rows * (so.height + 24), cols * so.width, CV_8UC3, cv::Scalar(255, 255, 255));
        for (std::size_t i = 0; i < tiles.size(); ++i)
            paste(canvas, tiles[i].second, static_cast<int>(i % cols), static_cast<int>(i / cols), tiles[i].first);
        ColorImage montage(canvas.cols, canvas.rows);
        for (int y = 0; y < canvas.rows; ++y) std::memcpy(montage.at(0, y), canvas.ptr(y), static_cast<std::size_t>(canvas.cols) * 3);
        if (auto err = save_color_png(out_dir + "/" + id + ".png", montage); !err.empty()) return err;
        report.scenes.push_back(std::move(so));
        if (progress) progress(line);
    }
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return {};
}

std::string to_markdown(const Report& r) {
    std::ostringstream os;
    os << "# rfcam eval\n\nEdge pixels within 2 px of the ground truth, matched one to one. "
          "F1 per method and scene; the mean is over the scenes where the method ran.\n\n";
    // The camera's variants (the suite's first scene; `rfcam eval` applies them to every scene).
    if (!r.scenes.empty()) {
        const SensorRecord& c = r.scenes.front().sensor;
        const sim::SensorModel& m = c.model;
        std::string v;
        if (m.demosaic) v += "; an RGGB mosaic and a bilinear demosaic";
        if (!m.plain_colour()) {
            if (m.colour_response != sim::SensorModel{}.colour_response)
                v += "; colour filters that overlap (report.json: sensor.colour_response)";
            if (m.white_balance != sim::SensorModel{}.white_balance)
                v += "; the ISP's white-balance gains [" + fmt(m.white_balance[0], 2) + ", " + fmt(m.white_balance[1], 2) +
                     ", " + fmt(m.white_balance[2], 2) + "]";
            v += m.ccm == sim::SensorModel{}.ccm ? "; the identity colour matrix"
                 : c.unmixed ? "; a colour matrix (report.json: sensor.ccm), taken out of the frames before the methods"
                             : "; a colour matrix (report.json: sensor.ccm), left in the frames";
        }
        if (c.pairs > 1) v += "; M1 and M2 each the mean of " + std::to_string(c.pairs) + " frames";
        if (!v.empty()) os << "Camera: " << v.substr(2) << ".\n\n";
    }
    // Which implementation ran each method (the same on every scene: one machine, one choice).
    {
        std::map<std::string, std::string> impl;
        for (const auto& s : r.scenes)
            for (const auto& res : s.results)
                if (res.ran && !res.implementation.empty()) impl.emplace(res.method, res.implementation);
        std::string v;
        for (const auto& m : r.methods)
            if (const auto it = impl.find(m); it != impl.end()) v += ", " + m + " " + it->second;
        if (!v.empty()) os << "Extractors: " << v.substr(2) << " (`fast-*`: the fast path, the reference's output bit for bit).\n\n";
    }
    os << "| scene |";
    for (const auto& m : r.methods) os << " " << m << " |";
    os << "\n|---|";
    for (std::size_t i = 0; i < r.methods.size(); ++i) os << "---|";
    os << "\n";
    std::map<std::string, std::pair<double, int>> mean;
    for (const auto& s : r.scenes) {
        os << "| " << s.scene << " |";
        for (const auto& res : s.results) {
            if (!res.ran) {
                os << " - |";
                continue;
            }
            os << " " << fmt(res.score.f1) << " |";
            auto& m = mean[res.method];
            m.first += res.score.f1, ++m.second;
        }
        os << "\n";
    }
    os << "| **mean** |";
    for (const auto& m : r.methods) {
        const auto it = mean.find(m);
        os << " **" << (it == mean.end() || !it->second.second ? std::string("-") : fmt(it->second.first / it->second.second)) << "** |";
    }
    os << "\n\n## Precision / recall / orientation accuracy (exact label; within one LED)\n\n";
    os << "| scene | method | precision | recall | F1 | orientation | within one | ms |\n|---|---|---|---|---|---|---|---|\n";
    for (const auto& s : r.scenes)
        for (const auto& res : s.results) {
            if (!res.ran) continue;
            os << "| " << s.scene << " | " << res.method << " | " << fmt(res.score.precision) << " | "
               << fmt(res.score.recall) << " | " << fmt(res.score.f1) << " | "
               << (res.score.labelled ? fmt(res.score.orientation_accuracy) : "-") << " | "
               << (res.score.labelled ? fmt(res.score.orientation_within_one) : "-") << " | " << fmt(res.ms, 1) << " |\n";
        }
    os << "\n## Recall by shadow width\n\nTrue edge pixels (after thinning) by the width of the widest LED shadow "
          "at the edge, and the share of them matched. A one-pixel shadow is the hardest case for every method.\n\n";
    os << "| scene | method | 1 px | 2 px | 3 px or more |\n|---|---|---|---|---|\n";
    for (const auto& s : r.scenes)
        for (const auto& res : s.results) {
            if (!res.ran) continue;
            os << "| " << s.scene << " | " << res.method << " |";
            for (int c = 0; c < EdgeScore::kWidthClasses; ++c)
                os << " " << (res.score.truth_by_width[c] ? fmt(res.score.recall_by_width(c)) + " of " + std::to_string(res.score.truth_by_width[c]) : std::string("-")) << " |";
            os << "\n";
        }
    os << "\nSuite evaluated in " << fmt(r.seconds, 1) << " s.\n";
    return os.str();
}

std::string to_json(const Report& r) {
    using json = nlohmann::ordered_json;
    // Rounded as the report has always written them (4 decimals for scores, 2 for times).
    const auto round_to = [](double v, int digits) {
        const double k = std::pow(10.0, digits);
        return std::round(v * k) / k;
    };
    // Classes of EdgeScore::width_class: the widest LED shadow at the true edge.
    const auto by_width = [&](const EdgeScore& e) {
        static const char* const names[EdgeScore::kWidthClasses] = {"1", "2", "3+"};
        json o = json::object();
        for (int c = 0; c < EdgeScore::kWidthClasses; ++c)
            o[names[c]] = {{"truth", e.truth_by_width[c]},
                           {"matched", e.matched_by_width[c]},
                           {"recall", round_to(e.recall_by_width(c), 4)}};
        return o;
    };
    json scenes = json::array();
    for (const auto& s : r.scenes) {
        json results = json::array();
        for (const auto& res : s.results) {
            if (!res.ran) continue;
            const auto& e = res.score;
            results.push_back({{"method", res.method},
                               {"precision", round_to(e.precision, 4)},
                               {"recall", round_to(e.recall, 4)},
                               {"f1", round_to(e.f1, 4)},
                               {"detected", e.detected},
                               {"truth", e.truth},
                               {"matched", e.matched},
                               {"orientation_accuracy", e.labelled ? json(round_to(e.orientation_accuracy, 4)) : json(nullptr)},
                               {"orientation_within_one", e.labelled ? json(round_to(e.orientation_within_one, 4)) : json(nullptr)},
                               {"ms", round_to(res.ms, 2)},
                               {"implementation", res.implementation},
                               {"recall_by_shadow_width", by_width(e)}});
        }
        const SensorRecord& c = s.sensor;
        const json sensor = {{"exposure_ms", round_to(c.exposure_ms, 3)}, {"analog_gain", round_to(c.analog_gain, 3)},
                             {"demosaic", c.model.demosaic}, {"white_balance", c.model.white_balance}, {"ccm", c.model.ccm},
                             {"colour_response", c.model.colour_response},
                             {"pairs", c.pairs}, {"unmixed", c.unmixed}, {"ring_chroma", round_to(c.ring_chroma, 3)}};
        scenes.push_back({{"scene", s.scene}, {"width", s.width}, {"height", s.height}, {"leds", s.leds}, {"results", results},
                          {"sensor", sensor}});
    }
    const json j = {{"seconds", round_to(r.seconds, 2)}, {"methods", r.methods}, {"scenes", scenes}};
    return j.dump(2, ' ', false, json::error_handler_t::replace) + "\n";
}

} // namespace rfcam::eval
