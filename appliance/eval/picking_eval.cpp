// SPDX-License-Identifier: MIT
// The bin-picking evaluation: render seeded bins, extract edges, match part models, score poses.
#include "picking_eval.hpp"

#include "image_io.hpp"
#include "rfcam/pipeline/canny.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <cstring>
#include <sstream>

namespace rfcam::eval {

namespace {

/// A number for JSON, null when not finite (JSON has no NaN).
nlohmann::json json_number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }


using namespace rfcam::pose;

M3 from_row_major(const std::array<double, 9>& r) {
    M3 m;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m.m[i][j] = r[static_cast<std::size_t>(i * 3 + j)];
    return m;
}

double median(std::vector<double> v) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string fmt(double v, int digits) {
    char b[32];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

struct Variant {
    std::string edges, matching;
    Method method;
    bool directed;
};

} // namespace

ColorImage draw_detections(const ColorImage& m1, const std::vector<Detection>& detections,
                           const std::vector<PartModel>& models, const Intrinsics& camera) {
    cv::Mat img(m1.height, m1.width, CV_8UC3);
    for (int y = 0; y < m1.height; ++y)
        for (int x = 0; x < m1.width; ++x) {
            const std::uint8_t* p = m1.pixels.data() + (static_cast<std::size_t>(y) * m1.width + x) * 3;
            img.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<std::uint8_t>(p[0] / 2), static_cast<std::uint8_t>(p[1] / 2), static_cast<std::uint8_t>(p[2] / 2));
        }
    const cv::Scalar colors[] = {{60, 255, 60}, {255, 200, 40}, {80, 200, 255}, {255, 90, 200}};
    std::vector<ModelEdgePoint> pts;
    for (std::size_t i = 0; i < detections.size(); ++i) {
        const Detection& d = detections[i];
        std::size_t mi = 0;
        while (mi < models.size() && models[mi].name != d.model) ++mi;
        if (mi == models.size()) continue;
        const cv::Scalar col = colors[mi % 4];
        render_model_edges(models[mi], d.pose, camera, 30.0, pts);
        for (const auto& e : pts) img.at<cv::Vec3b>(static_cast<int>(e.y), static_cast<int>(e.x)) = cv::Vec3b(static_cast<std::uint8_t>(col[0]), static_cast<std::uint8_t>(col[1]), static_cast<std::uint8_t>(col[2]));
        for (const Segment& s : d.matched)
            cv::line(img, {static_cast<int>(std::lround(s.x0)), static_cast<int>(std::lround(s.y0))},
                     {static_cast<int>(std::lround(s.x1)), static_cast<int>(std::lround(s.y1))}, col, 2, cv::LINE_AA);
        double u, v;
        camera.project(d.pose.t, u, v);
        const cv::Point c{static_cast<int>(std::lround(u)), static_cast<int>(std::lround(v))};
        cv::circle(img, c, 4, col, -1, cv::LINE_AA);
        cv::putText(img, std::to_string(i + 1), c + cv::Point(6, -6), cv::FONT_HERSHEY_SIMPLEX, 0.6, cv::Scalar(255, 255, 255), 2, cv::LINE_AA);
    }
    ColorImage out(m1.width, m1.height);
    for (int y = 0; y < m1.height; ++y) std::memcpy(out.at(0, y), img.ptr(y), static_cast<std::size_t>(m1.width) * 3);
    return out;
}

std::string run_picking(const PickingOptions& o, PickingReport& report, const Progress& progress) {
    const auto t0 = std::chrono::steady_clock::now();
    report = {};
    report.options = o;
    if (o.seeds < 1 || o.seeds > 1000) return "--seeds must be 1..1000";
    if (o.scene != "bin" && o.scene != "bin-mixed") return "picking scene must be bin or bin-mixed";
    if (auto err = sim::check_size(o.width, o.height); !err.empty()) return err;
    std::vector<std::string> names = o.models;
    if (names.empty()) {
        if (o.scene == "bin") names = {"flange-shaft"};
        else
            for (const auto& m : builtin_models()) names.push_back(m.name);
    }
    if (!o.out_dir.empty()) {
        std::error_code ec;
        std::filesystem::create_directories(o.out_dir, ec);
        if (ec) return o.out_dir + ": cannot create (" + ec.message() + ")";
    }
    const std::vector<Variant> all = {{"two-shot", "directed", Method::TwoShot, true},
                                      {"two-shot", "plain", Method::TwoShot, false},
                                      {"conventional", "directed", Method::Conventional, true},
                                      {"canny", "plain", Method::Canny, false}};
    std::vector<Variant> variants;
    for (const Variant& v : all)
        if (o.variants.empty() || std::find(o.variants.begin(), o.variants.end(), v.edges + "/" + v.matching) != o.variants.end())
            variants.push_back(v);
    for (const std::string& name : o.variants)
        if (std::none_of(all.begin(), all.end(), [&](const Variant& v) { return v.edges + "/" + v.matching == name; }))
            return "unknown variant '" + name + "' (two-shot/directed, two-shot/plain, conventional/directed, canny/plain)";
    for (const auto& v : variants) {
        PickingRow row;
        row.edges = v.edges, row.matching = v.matching;
        report.rows.push_back(row);
    }
    const Intrinsics cam = Intrinsics::for_size(o.width, o.height);
    // One matcher per matching variant (the templates are the same; the transforms differ).
    Matcher directed, plain;
    MatchParams pd;
    pd.min_score = o.min_score;
    if (!o.use_shading) pd.shading_margin_px = 0.0;
    MatchParams pp = pd;
    pp.chamfer.directed = false;
    pp.chamfer.channels = pd.chamfer.channels / 2;
    for (const auto& n : names) {
        const PartModel* m = find_builtin_model(n);
        if (!m) return "unknown model '" + n + "'";
        if (auto err = directed.add_model(*m, cam, pd); !err.empty()) return err;
        if (auto err = plain.add_model(*m, cam, pp); !err.empty()) return err;
    }
    report.templates = directed.templates();
    sim::VirtualRig rig;
    for (int k = 0; k < o.seeds; ++k) {
        const int seed = o.first_seed + k;
        sim::SimConfig cfg = sim::default_config(o.scene, static_cast<std::uint64_t>(seed));
        cfg.scene.width = o.width, cfg.scene.height = o.height, cfg.scene.size_given = true;
        cfg.pairs = o.pairs;
        sim::CaptureSet cap;
        if (auto err = sim::render_capture_set(cfg, rig, cap); !err.empty()) return o.scene + " seed " + std::to_string(seed) + ": " + err;
        const Frames frames = cap.frames();
        const Rig& ring = cap.ring.rig;
        report.parts += static_cast<int>(cap.scene.parts.size());
        std::string line = "[" + std::to_string(k + 1) + "/" + std::to_string(o.seeds) + "] " + o.scene + " seed " + std::to_string(seed) + ":";
        std::map<Method, std::pair<EdgeMap, double>> edges;
        Plane<std::uint8_t> white;
        white_image(frames.m1, frames.m2, white);
        const pose::SupportPlane floor{{cap.scene.support_normal.x, cap.scene.support_normal.y, cap.scene.support_normal.z},
                                       cap.scene.support_offset_mm};
        for (std::size_t vi = 0; vi < variants.size(); ++vi) {
            const Variant& v = variants[vi];
            PickingRow& row = report.rows[vi];
            if (!edges.count(v.method)) {
                ExtractorParams p;
                p.two_shot.noise = NoiseModel::fit(cap.noise);
                std::string err;
                auto ex = make_extractor(v.method, ring, p, err);
                if (!ex) return v.edges + ": " + err;
                EdgeMap e;
                const auto a = std::chrono::steady_clock::now();
                if (auto xerr = ex->extract(frames, e); !xerr.empty()) return v.edges + ": " + xerr;
                edges[v.method] = {std::move(e), std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count()};
            }
            const auto& [e, ms_edges] = edges[v.method];
            Matcher& matcher = v.directed ? directed : plain;
            matcher.set_support(o.use_floor && cap.scene.has_support ? &floor : nullptr);
            matcher.set_shading_image(white.view());
            std::vector<Detection> det;
            const auto a = std::chrono::steady_clock::now();
            MatchStats ms;
            if (auto err = matcher.detect(e.labels.view(), ring, det, &ms); !err.empty()) return err;
            row.ms_transform += ms.ms_lines + ms.ms_transform;
            row.ms_search += ms.ms_search;
            row.ms_refine += ms.ms_refine;
            row.ms_match += std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count();
            row.ms_edges += ms_edges;
            ++row.images;
            row.detections += static_cast<int>(det.size());
            // Each detection against every part: correct when model, position and rotation agree.
            std::vector<DetectionRecord> recs(det.size());
            for (std::size_t i = 0; i < det.size(); ++i)
            {
                recs[i] = {seed, vi, det[i].model, det[i].score, det[i].cost_px, det[i].coverage};
                recs[i].shading = matcher.shading_agreement(matcher.model_index(det[i].model), det[i].pose);
            }
            for (const sim::PartTruth& part : cap.scene.parts) {
                const PartModel* m = find_builtin_model(part.model);
                const bool wanted = m && std::find(names.begin(), names.end(), part.model) != names.end();
                const bool top = wanted && part.visible_fraction >= o.topmost_visible;
                const V3 t{part.position_mm.x, part.position_mm.y, part.position_mm.z};
                const M3 R = from_row_major(part.rotation);
                // The matcher's cost at the part's true pose, rendered once when a record needs it.
                double truth_cost = -1, truth_cov = -1;
                auto truth = [&] {
                    if (truth_cost < 0) matcher.evaluate(matcher.model_index(part.model), Pose{R, t}, truth_cost, truth_cov);
                };
                double best_t = 1e9, best_r = 1e9;
                for (std::size_t i = 0; i < det.size(); ++i) {
                    if (!m || det[i].model != part.model) continue;
                    const double te = norm(det[i].pose.t - t), re = rotation_error_deg(*m, det[i].pose.R, R);
                    if (recs[i].t_err_mm < 0 || te < recs[i].t_err_mm) {
                        truth();
                        recs[i].t_err_mm = te, recs[i].r_err_deg = re, recs[i].part_visible = part.visible_fraction;
                        recs[i].dz_mm = det[i].pose.t.z - t.z;
                        recs[i].truth_cost_px = truth_cost, recs[i].truth_coverage = truth_cov;
                        recs[i].truth_shading = matcher.shading_agreement(matcher.model_index(part.model), Pose{R, t});
                    }
                    if (te <= o.tol_mm && re <= o.tol_deg) {
                        recs[i].correct = true;
                        if (te < best_t) best_t = te, best_r = re;
                    }
                }
                if (!top) continue;
                ++row.topmost;
                if (best_t < 1e9) {
                    ++row.found;
                    row.t_err_mm.push_back(best_t);
                    row.r_err_deg.push_back(best_r);
                } else {
                    truth();
                    MissRecord miss{seed, vi, part.model, truth_cost, truth_cov};
                    for (const Detection& dd : det) {
                        const double dist = norm(dd.pose.t - t);
                        if (dd.model == part.model && (miss.nearest_det_mm < 0 || dist < miss.nearest_det_mm)) miss.nearest_det_mm = dist;
                    }
                    report.missed.push_back(miss);
                }
            }
            for (const DetectionRecord& rec : recs) row.false_detections += !rec.correct;
            report.detections.insert(report.detections.end(), recs.begin(), recs.end());
            if (vi == 0 && !o.out_dir.empty()) {
                const ColorImage vis = draw_detections(cap.m1, det, matcher.models(), cam);
                if (auto err = save_color_png(o.out_dir + "/picking-" + o.scene + "-s" + std::to_string(seed) + ".png", vis); !err.empty()) return err;
            }
            line += " " + v.edges + "/" + v.matching + " " + std::to_string(det.size()) + " det";
        }
        if (progress) progress(line);
    }
    report.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return {};
}

int picking_command(PickingOptions o, const std::string& size, const std::string& variants) {
    std::stringstream vs(variants);
    for (std::string v; std::getline(vs, v, ',');)
        if (!v.empty()) o.variants.push_back(v);
    char x = 0;
    std::istringstream ss(size);
    if (!(ss >> o.width >> x >> o.height) || x != 'x' || !ss.eof()) {
        std::fprintf(stderr, "rfcam eval: --size: expected WxH, got '%s'\n", size.c_str());
        return 2;
    }
    PickingReport report;
    const std::string err = run_picking(o, report, [](const std::string& line) { std::fprintf(stderr, "%s\n", line.c_str()); });
    if (!err.empty()) {
        std::fprintf(stderr, "rfcam eval: %s\n", err.c_str());
        return err.find("seed ") != std::string::npos ? 1 : 2;
    }
    for (auto [name, text] : {std::pair{"/picking.md", picking_markdown(report)}, std::pair{"/picking.json", picking_json(report)}}) {
        std::FILE* f = std::fopen((o.out_dir + name).c_str(), "w");
        if (!f || std::fputs(text.c_str(), f) < 0 || std::fclose(f) != 0) {
            std::fprintf(stderr, "rfcam eval: %s%s: write error\n", o.out_dir.c_str(), name);
            return 1;
        }
    }
    std::fputs(picking_markdown(report).c_str(), stdout);
    return 0;
}

std::string picking_markdown(const PickingReport& r) {
    std::ostringstream os;
    const auto& o = r.options;
    os << "# rfcam eval --picking\n\n" << o.seeds << " seeded `" << o.scene << "` scenes at " << o.width << "x" << o.height
       << " (" << r.parts << " parts, " << r.templates << " templates). A part is topmost when at least "
       << fmt(100 * o.topmost_visible, 0) << "% of it is visible; a detection is correct within " << fmt(o.tol_mm, 0)
       << " mm and " << fmt(o.tol_deg, 0) << " degrees of a part of its model (errors modulo the model's symmetries), false otherwise.\n\n";
    os << "| edges | matching | topmost found | median translation (mm) | median rotation (deg) | false / image | edges ms / frame | matching ms / frame (transforms + search + refinement) |\n";
    os << "|---|---|---|---|---|---|---|---|\n";
    for (const auto& row : r.rows) {
        const double n = std::max(1, row.images);
        os << "| " << row.edges << " | " << row.matching << " | " << row.found << "/" << row.topmost << " ("
           << fmt(row.topmost ? 100.0 * row.found / row.topmost : 0.0, 1) << "%) | " << fmt(median(row.t_err_mm), 2) << " | "
           << fmt(median(row.r_err_deg), 2) << " | " << fmt(row.false_detections / n, 2) << " | " << fmt(row.ms_edges / n, 1)
           << " | " << fmt(row.ms_match / n, 0) << " (" << fmt(row.ms_transform / n, 0) << " + " << fmt(row.ms_search / n, 0)
           << " + " << fmt(row.ms_refine / n, 0) << ") |\n";
    }
    os << "\nWall time " << fmt(r.seconds, 1) << " s (rendering included).\n";
    return os.str();
}

std::string picking_json(const PickingReport& r) {
    nlohmann::json j;
    j["scene"] = r.options.scene;
    j["seeds"] = r.options.seeds;
    j["width"] = r.options.width;
    j["height"] = r.options.height;
    j["parts"] = r.parts;
    j["templates"] = r.templates;
    j["seconds"] = r.seconds;
    for (const auto& row : r.rows) {
        const double n = std::max(1, row.images);
        j["rows"].push_back({{"edges", row.edges},
                             {"matching", row.matching},
                             {"images", row.images},
                             {"topmost", row.topmost},
                             {"found", row.found},
                             {"detection_rate", row.topmost ? double(row.found) / row.topmost : 0.0},
                             {"median_translation_mm", median(row.t_err_mm)},
                             {"median_rotation_deg", median(row.r_err_deg)},
                             {"false_per_image", row.false_detections / n},
                             {"detections", row.detections},
                             {"edges_ms_per_frame", row.ms_edges / n},
                             {"matching_ms_per_frame", row.ms_match / n},
                             {"transform_ms_per_frame", row.ms_transform / n},
                             {"search_ms_per_frame", row.ms_search / n},
                             {"refine_ms_per_frame", row.ms_refine / n}});
    }
    // Which image, row and model a record is of.
    auto record = [&](int seed, std::size_t row, const std::string& model) {
        return nlohmann::json{{"seed", seed}, {"edges", r.rows[row].edges}, {"matching", r.rows[row].matching}, {"model", model}};
    };
    j["detections"] = nlohmann::json::array();
    for (const auto& d : r.detections) {
        nlohmann::json e = record(d.seed, d.row, d.model);
        e.update({{"score", d.score},
                                   {"cost_px", d.cost_px},
                                   {"coverage", d.coverage},
                                   {"correct", d.correct},
                                   {"nearest_t_err_mm", d.t_err_mm},
                                   {"nearest_dz_mm", d.dz_mm},
                                   {"nearest_r_err_deg", d.r_err_deg},
                                   {"nearest_visible", d.part_visible},
                                   {"nearest_truth_cost_px", d.truth_cost_px},
                                   {"nearest_truth_coverage", d.truth_coverage},
                                   {"shading", json_number(d.shading)},
                                   {"nearest_truth_shading", json_number(d.truth_shading)}});
        j["detections"].push_back(std::move(e));
    }
    j["missed"] = nlohmann::json::array();
    for (const auto& m : r.missed) {
        nlohmann::json e = record(m.seed, m.row, m.model);
        e.update({{"truth_cost_px", m.truth_cost_px}, {"truth_coverage", m.truth_coverage}, {"nearest_detection_mm", m.nearest_det_mm}});
        j["missed"].push_back(std::move(e));
    }
    return j.dump(2) + "\n";
}

} // namespace rfcam::eval
