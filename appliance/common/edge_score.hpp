// SPDX-License-Identifier: MIT
// Scoring an edge map against ground truth: precision, recall, F1 within a
// pixel tolerance with one-to-one matching, and orientation accuracy.
#pragma once

#include "rfcam/pipeline/image.hpp"

namespace rfcam {

struct EdgeScore {
    int detected = 0;     // edge pixels in the map, after thinning
    int truth = 0;        // ground-truth edge pixels, after thinning
    int detected_raw = 0; // edge pixels in the map as given
    int truth_raw = 0;    // ground-truth edge pixels as given
    int matched = 0;      // one-to-one pairs within the tolerance
    double precision = 0.0, recall = 0.0, f1 = 0.0;
    int labelled = 0;                   // matched pairs where the map has an LED label
    double orientation_accuracy = 0.0;  // of those, same label as the truth
    double orientation_within_one = 0.0; // label off by at most one LED around the ring
    /// With a shadow-width plane (score_edges' `gt_shadow_width`): the
    /// ground-truth pixels (after thinning) and the matched ones by the width
    /// of the widest LED shadow at the true edge, in classes 1, 2 and 3 or
    /// more pixels (a width under 1 px counts as 1). Where one-pixel shadows
    /// are missed shows here first.
    static constexpr int kWidthClasses = 3;
    int truth_by_width[kWidthClasses] = {};
    int matched_by_width[kWidthClasses] = {};
    [[nodiscard]] static int width_class(float width_px);
    [[nodiscard]] double recall_by_width(int c) const {
        return truth_by_width[c] ? double(matched_by_width[c]) / truth_by_width[c] : 0.0;
    }
};

/// Thins an edge mask (nonzero = edge) in place to 8-connected lines one
/// pixel wide: Guo-Hall thinning (two parallel sub-iterations per round),
/// then sequential raster-order passes that drop staircase corners (a pixel
/// with two orthogonal 4-neighbours whose shared diagonal is background and
/// whose removal keeps its neighbours 8-connected), both repeated until
/// nothing changes. Removed pixels become 0; kept pixels keep their value.
/// Topology is preserved: isolated pixels, line endpoints and 1- or 2-pixel
/// segments stay; straight horizontal, vertical and 45-degree lines are unchanged.
/// Returns the number of pixels removed.
int thin_edge_mask(ByteView mask);

/// `labels`: 0 none, 1..N LED labels, anything else (Canny's 255) an edge
/// without orientation. `gt_edges`: nonzero on true edges; `gt_labels`: 1..N.
/// With `thin` (the scoring rule), both the map and the ground truth are
/// first thinned by thin_edge_mask(), so that a slanted edge counts one pixel
/// per step on both sides; detected pixels keep their labels, ground-truth
/// labels are read at the kept ground-truth pixels.
/// Pairs (detected, true) closer than `tolerance_px` (Euclidean) are matched
/// greedily in order of increasing distance, each pixel at most once: a
/// deterministic stand-in for the optimal assignment that it matches on thin edges.
/// `gt_shadow_width` (optional, same size): the widest LED shadow at each
/// true edge pixel (GroundTruth::shadow_width_px), for the recall by width.
EdgeScore score_edges(ConstByteView labels, ConstByteView gt_edges, ConstByteView gt_labels, int n_leds,
                      double tolerance_px = 2.0, bool thin = true, ConstFloatView gt_shadow_width = {});

} // namespace rfcam
