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
    std::string out_dir;        // when set: a picture of the detections per seed (the first row's)
    /// Rows to run, as "edges/matching" (two-shot/directed, two-shot/plain,
    /// conventional/directed, canny/plain); empty: all four.
    std::vector<std::string> variants;
    /// The matcher's min_score (MatchParams): detections scoring below are dropped.
    double min_score = pose::MatchParams{}.min_score;
    /// Tell the matcher the plane the parts rest on (the scene's bin floor), as a calibrated cell would.
    bool use_floor = true;
    /// The shading check (M1 + M2's brightness against the model's faces: MatchParams::shading_margin_px).
    bool use_shading = true;
    /// M1 and M2 each the mean of this many frames of the still bin (SimConfig::pairs, rfcamd's average_pairs).
    int pairs = 1;
};

/// Every detection of a row, against the part of its model nearest to it.
struct DetectionRecord {
    int seed = 0;
    std::size_t row = 0;          // index into PickingReport::rows
    std::string model;
    double score = 0, cost_px = 0, coverage = 0;
    bool correct = false;
    double t_err_mm = -1, r_err_deg = -1; // to the nearest part of the model (-1: none)
    double dz_mm = 0;                     // of t_err_mm, the depth: detection z - true z (camera frame)
    double part_visible = 0;      // that part's visible fraction
    double truth_cost_px = -1, truth_coverage = -1; // the matcher's cost and coverage at that part's true pose
    double shading = 0, truth_shading = 0; // the matcher's shading agreement at the detection and at that part's true pose (NaN: none)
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

/// A topmost part a row did not find.
struct MissRecord {
    int seed = 0;
    std::size_t row = 0;
    std::string model;
    double truth_cost_px = -1, truth_coverage = -1; // the matcher's cost and coverage at its true pose
    double nearest_det_mm = -1;   // to the nearest detection of its model (-1: none)
};

struct PickingReport {
    PickingOptions options;
    std::vector<PickingRow> rows;
    std::vector<DetectionRecord> detections;
    std::vector<MissRecord> missed;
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
/// `size` is WxH; `variants` a comma-separated list of rows (empty: all).
int picking_command(PickingOptions options, const std::string& size, const std::string& variants);

/// Detections drawn over the dimmed M1: each model's edges at its pose (the
/// matched ones thick), its rank and the part origin.
ColorImage draw_detections(const ColorImage& m1, const std::vector<pose::Detection>& detections,
                           const std::vector<pose::PartModel>& models, const pose::Intrinsics& camera);

} // namespace rfcam::eval
