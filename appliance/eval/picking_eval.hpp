// SPDX-License-Identifier: MIT
// The bin-picking evaluation (rfcam eval --picking): seeded bin scenes of the
// virtual rig, edges from several methods, part poses by directional chamfer
// matching, scored against the rig's part poses.
#pragma once

#include "eval.hpp"
#include "rfcam/pose/matcher.hpp"

#include <string>
#include <vector>

namespace rfcam::eval {

struct PickingOptions {
    std::string scene = "bin";  // "bin" (flange shafts) or "bin-mixed" (three models)
    int seeds = 20;             // seeds first_seed .. first_seed + seeds - 1
    int first_seed = 1;
    int width = 1024, height = 768;
    /// Models to look for; empty: the scene's (bin: flange-shaft, bin-mixed: all built-in ones).
    std::vector<std::string> models;
    double topmost_visible = 0.98; // a part counts as topmost when this much of it is visible
    double tol_mm = 10.0, tol_deg = 10.0; // a detection is correct within both
    std::string out_dir;        // when set: a picture of the detections per seed (two-shot)
};

/// One row: an edge method with a matching variant.
struct PickingRow {
    std::string edges;    // "two-shot", "conventional", "canny"
    std::string matching; // "directed" (LED side of each edge) or "plain" (FDCM orientation only)
    int images = 0, topmost = 0, found = 0, detections = 0, false_detections = 0;
    std::vector<double> t_err_mm, r_err_deg; // of the topmost parts found
    double ms_edges = 0, ms_match = 0;       // sums over the images
    double ms_transform = 0, ms_search = 0, ms_refine = 0; // matching's parts: lines + distance transforms, search, refinement
};

struct PickingReport {
    PickingOptions options;
    std::vector<PickingRow> rows;
    int parts = 0;       // parts in all scenes
    int templates = 0;   // templates of all models
    double seconds = 0;
};

std::string run_picking(const PickingOptions& options, PickingReport& report, const Progress& progress);
std::string picking_markdown(const PickingReport& report);
std::string picking_json(const PickingReport& report);

/// `rfcam eval --picking`: runs and writes OUT/picking.md, OUT/picking.json
/// and the pictures; errors are one line on stderr. Returns the exit code
/// (0, 1 failure, 2 bad input).
int picking_command(const std::string& scene, int seeds, const std::string& size, const std::string& out_dir);

/// Detections drawn over the dimmed M1: each model's edges at its pose (the
/// matched ones thick), its rank and the part origin.
ColorImage draw_detections(const ColorImage& m1, const std::vector<pose::Detection>& detections,
                           const std::vector<pose::PartModel>& models, const pose::Intrinsics& camera);

} // namespace rfcam::eval
