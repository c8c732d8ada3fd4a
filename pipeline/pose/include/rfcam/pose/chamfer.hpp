// SPDX-License-Identifier: MIT
// Oriented line segments of an edge map and the directional chamfer distance
// of Fast Directional Chamfer Matching (Liu et al., CVPR 2010).
//
// Edges are first fitted with line segments. Each segment has an orientation:
// the angle of its outward normal. With the rainbow camera's labels the
// normal is *directed* (the label's LED lies on the shadow side, outside the
// object: docs/architecture.md), so orientations cover 360 degrees; without
// labels (Canny) only the line's direction is known, 180 degrees.
//
// The directional distance transform DT3(x, c) = min over edge points e of
// |x - x_e| + lambda |phi(c) - phi(e)| is computed per quantized orientation
// channel c (one Euclidean distance transform per channel, then the
// orientation term by forward and backward passes over the channels), then
// summed along the channel's line direction into an integral image, so the
// cost of a template segment of that orientation is two lookups.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <cmath>
#include <vector>

namespace rfcam::pose {

struct Segment {
    double x0 = 0, y0 = 0, x1 = 0, y1 = 0; // end points (pixels)
    double normal_deg = 0.0;                // outward normal angle, [0, 360) (directed) or [0, 180)
    bool directed = false;                  // the normal's side is known (from the labels)
    [[nodiscard]] double length() const { return std::hypot(x1 - x0, y1 - y0); }
};

struct LineFitParams {
    double max_deviation_px = 1.2; // a chain is split where it leaves the chord by more
    int min_pixels = 6;            // shorter pieces are dropped
};

/// Fits segments to the edge pixels of a label map (0 none; 1..N LED k-1;
/// other values: an edge without a side). Chains of 8-connected pixels are
/// traced and split recursively at the point farthest from the chord.
/// A segment is directed when its pixels carry LED labels: its normal is the
/// perpendicular on the side of their LEDs' mean direction.
std::vector<Segment> fit_segments(ConstByteView labels, const Rig& rig, const LineFitParams& params = {});

struct ChamferParams {
    bool directed = true;     // 360-degree orientations (LED side) or 180 (plain FDCM)
    int channels = 24;        // over 360 degrees when directed, 12 over 180 otherwise (15 degrees each)
    double lambda_px_per_rad = 2.5; // orientation cost (15 degrees: 0.65 px)
    double tau_px = 16.0;     // distances are truncated here
};

class DirectionalChamfer {
public:
    /// Builds the transforms for an image of w x h from its segments
    /// (undirected segments count in both opposite channels when directed).
    void build(const std::vector<Segment>& segments, int width, int height, const ChamferParams& params);

    [[nodiscard]] int width() const { return w_; }
    [[nodiscard]] int height() const { return h_; }
    [[nodiscard]] int channels() const { return q_; }
    [[nodiscard]] const ChamferParams& params() const { return p_; }
    /// The channel of an outward normal angle (degrees).
    [[nodiscard]] int channel_of(double normal_deg) const;
    /// DT3 at pixel (x, y) in channel c (inside the image).
    [[nodiscard]] float dt(int c, int x, int y) const;
    /// DT3 at a sub-pixel point (bilinear; tau outside the image).
    [[nodiscard]] double dt_at(int c, double x, double y) const;
    /// Sum of DT3 over the digital line from (x0, y0) toward (x1, y1) in
    /// channel c, through the integral image: `samples` gets the number of
    /// pixels summed. False when the line leaves the image.
    bool line_sum(int c, double x0, double y0, double x1, double y1, double& sum, int& samples) const;
    /// The same sum by visiting the pixels one by one (for checking).
    bool line_sum_direct(int c, double x0, double y0, double x1, double y1, double& sum, int& samples) const;

private:
    // The digital line through (x, y) of channel c visits, for x-major
    // channels, (x + k, y + r(x + k) - r(x)) with r(x) = round(x * slope).
    struct LineGeom {
        bool x_major = true;
        double slope = 0.0;
    };
    [[nodiscard]] int offset(const LineGeom& g, int a) const;
    ChamferParams p_;
    int w_ = 0, h_ = 0, q_ = 0;
    std::vector<LineGeom> geom_;
    std::vector<std::vector<float>> dt_, integral_;
};

} // namespace rfcam::pose
