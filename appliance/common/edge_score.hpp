// SPDX-License-Identifier: MIT
// Scoring an edge map against ground truth: precision, recall, F1 within a
// pixel tolerance with one-to-one matching, and orientation accuracy.
#pragma once

#include "rfcam/pipeline/image.hpp"

namespace rfcam {

struct EdgeScore {
    int detected = 0; // edge pixels in the map
    int truth = 0;    // ground-truth edge pixels
    int matched = 0;  // one-to-one pairs within the tolerance
    double precision = 0.0, recall = 0.0, f1 = 0.0;
    int labelled = 0;                   // matched pairs where the map has an LED label
    double orientation_accuracy = 0.0;  // of those, same label as the truth
    double orientation_within_one = 0.0; // label off by at most one LED around the ring
};

/// `labels`: 0 none, 1..N LED labels, anything else (Canny's 255) an edge
/// without orientation. `gt_edges`: nonzero on true edges; `gt_labels`: 1..N.
/// Pairs (detected, true) closer than `tolerance_px` (Euclidean) are matched
/// greedily in order of increasing distance, each pixel at most once: a
/// deterministic stand-in for the optimal assignment that it matches on thin edges.
EdgeScore score_edges(ConstByteView labels, ConstByteView gt_edges, ConstByteView gt_labels, int n_leds,
                      double tolerance_px = 2.0);

} // namespace rfcam
