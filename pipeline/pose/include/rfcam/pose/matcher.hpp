// SPDX-License-Identifier: MIT
// Bin picking: part poses from oriented depth edges by directional chamfer matching.
//
// Templates are rendered from each part model over a grid of out-of-plane
// tilts and depths, with the part on the optical axis, and fitted with line
// segments. A hypothesis places a template's longest segment on an image
// segment of the same orientation (directed by the label's LED when the
// edges carry labels): that fixes the in-plane rotation, and the template
// slides along the image segment over the positions where they overlap. Its
// cost is the directional chamfer distance of all of its segments, read from
// the integral images in O(segments), with early rejection. The best
// hypotheses after non-maximum suppression become 6-DOF poses (perspective
// taken into account) and are refined against the directional distance
// transform at sub-pixel positions, the model re-rendered at each round.
#pragma once

#include "rfcam/pose/chamfer.hpp"
#include "rfcam/pose/model.hpp"

#include <atomic>
#include <string>
#include <vector>

namespace rfcam::pose {

struct MatchParams {
    ChamferParams chamfer;        // chamfer.directed: use the LED side of each edge (else plain FDCM)
    LineFitParams lines;
    std::vector<double> depths_mm{450.0, 475.0, 500.0}; // template depths (scale)
    int tilt_steps = 5;           // per tilt axis, over +-tilt of the model
    double ring_radius_mm = 30.0; // for the template's internal depth edges
    int anchors = 3;              // longest template segments put on image segments
    double slide_step_px = 3.0;
    double piece_px = 16.0;       // template segments are cut into pieces of at most this length
    double coarse_cost_px = 3.0;  // mean chamfer cost a hypothesis must reach
    int max_candidates = 60;      // hypotheses refined (after suppression)
    double nms_px = 18.0;         // hypotheses whose reference points are nearer are one site:
    int per_site = 3;             //   at most this many per site, of different in-plane angles
    int refine_rounds = 3;
    double point_cap_px = 5.0;    // refinement and scoring: a model edge point costs at most this
    double refine_first_cap_px = 10.0; // the cap in the first round of each refinement
    double matched_px = 2.5;      // a model edge point (or segment) is matched below this cost
    double accept_cost_px = 2.0;  // a detection's mean cost after refinement
    double min_coverage = 0.7;    // fraction of its edge points matched
    double nms_mm = 25.0;         // detections whose origins are nearer: the better one stays
    double restart_deg = 20.0;    // each detection restarts turned by +-1 and +-2 times this (and +-1/2, with the shading check) and 180 degrees about each own axis (0: none)
    double restart_margin_px = 0.5; // a restart is refined to the end when its first round is within this of the best
    /// Of the restarts within this of the best cost, one whose shading agrees
    /// with the white-light image by more than shading_gain (rank correlation)
    /// replaces it (0: off; needs set_shading_image()).
    double shading_margin_px = 0.3;
    double shading_gain = 0.1;
    /// Within shading_margin_px of the lowest cost, the pose of lowest
    /// cost - shading_weight_px x agreement is chosen first (0: the lowest cost).
    double shading_weight_px = 1.0;
    double min_score = 0.4;       // detections scoring below are dropped (near both the cost and the coverage limit)
    double claim_px = 2.0;        // an edge point within this of a better detection's outline is not matched again: coverage recounted (0: off)
    int max_detections = 40;
    /// The plane the parts rest on (the bin's floor), when known: a pose
    /// reaching more than `support_margin_mm` under it is refused, as
    /// physically impossible (depth and tilt trade off in a silhouette, and
    /// a pose too far away with the tilt making up for it pierces the floor).
    bool use_support = false;
    SupportPlane support;
    double support_margin_mm = 5.0; // contact, and the floor's own tilt under a plane taken at one depth
};

struct Detection {
    std::string model;
    Pose pose;                        // camera <- part
    double x_mm = 0, y_mm = 0, z_mm = 0;
    double roll_deg = 0, pitch_deg = 0, yaw_deg = 0;
    double cost_px = 0.0;             // mean directional chamfer cost of the model's edges
    double coverage = 0.0;            // fraction of the model's edge pixels matched
    double score = 0.0;               // coverage * (1 - cost / accept): higher is better
    std::vector<Segment> matched;     // the model's edge segments at the pose that matched image edges
};

struct MatchStats {
    int image_segments = 0;
    long long hypotheses = 0;
    int candidates = 0;
    double ms_lines = 0, ms_transform = 0, ms_search = 0, ms_refine = 0;
};

/// The surface as under white light: the mean of the six channel values of
/// M1 and M2 (together they light every point with the whole hue circle
/// twice), or of M1's three when M2 is empty (or of another size): away from
/// shadows every LED of the ring lights a point alike, so M1's brightness is
/// the same shading, with more noise. M1 empty: an empty image.
void white_image(ColorView m1, ColorView m2, Plane<std::uint8_t>& out);

class Matcher {
public:
    /// Renders the templates of a model (once). The camera and parameters of
    /// the first model added apply to all. Returns empty, or what is wrong with the model.
    std::string add_model(const PartModel& model, const Intrinsics& camera, const MatchParams& params);
    [[nodiscard]] int templates() const { return static_cast<int>(views_.size()); }
    [[nodiscard]] const std::vector<PartModel>& models() const { return models_; }

    /// Detections in a label map (0 none, 1..N LED k-1, other values: edges
    /// without a side), best first. The map's size must be the camera's.
    std::string detect(ConstByteView labels, const Rig& rig, std::vector<Detection>& out, MatchStats* stats = nullptr);
    /// A flag detect() checks between the steps of a frame (before and after
    /// the transforms, between template views of the search, between
    /// hypotheses and refinement rounds): once it is set, detect() returns
    /// "cancelled" with no detections. It does not change any result. Null: never.
    void set_cancel_flag(const std::atomic<bool>* flag) { cancel_ = flag; }

    /// Sets or clears (nullptr) the support plane of the next detect() calls
    /// (MatchParams::use_support); after add_model(), whose first call takes all of MatchParams.
    void set_support(const SupportPlane* plane) {
        p_.use_support = plane != nullptr;
        if (plane) p_.support = *plane;
    }

    /// The white-light image of the next detect() calls (`white_image()` of M1
    /// and M2), for the shading check; an empty view: none. The view must stay
    /// valid until detect() returns.
    void set_shading_image(ConstByteView white) { white_ = white; }
    /// How well the part's shading at `pose` agrees with the white-light
    /// image: the rank correlation (Spearman) between how squarely each
    /// interior pixel of the model faces the camera, which is how bright the
    /// ring lights it, and its brightness in the image; NaN without an image
    /// or with fewer than 50 usable pixels.
    [[nodiscard]] double shading_agreement(int model, const Pose& pose) const;

    /// The directional chamfer cost (mean, px) and coverage of a model at a pose (after detect()).
    void evaluate(int model, const Pose& pose, double& cost_px, double& coverage) const;
    /// The index of a model added by its name (as evaluate() takes it), or -1.
    [[nodiscard]] int model_index(const std::string& name) const;

private:
    struct Piece {
        double x0, y0, x1, y1, normal_deg, len;
    };
    struct View {
        int model = 0;
        M3 R;
        double depth = 0;
        std::vector<Segment> segs; // relative to the projection of the part origin
        std::vector<Piece> pieces; // longest first
        std::vector<int> anchors;  // indices into segs
        double total_len = 0;
    };
    struct Hyp {
        double cost;
        int view;
        double psi_deg, px, py;
    };
    struct Probe {
        V3 local, local_normal;
    };
    void probes(int model, const Pose& pose, std::vector<Probe>& out, bool coarse) const;
    /// At most about 300 of a rendering's edge points, evenly taken.
    static void probes_of(const std::vector<ModelEdgePoint>& pts, std::vector<Probe>& out);
    double probe_cost(const std::vector<Probe>& pr, const Pose& pose, double* coverage, double cap = 0.0) const;
    /// A probe at `pose`: its pixel and its directional distance; false behind the camera.
    bool probe_at(const Probe& q, const Pose& pose, double& u, double& v, double& dt) const;
    Pose refine(int model, Pose pose, int rounds) const;
    /// coverage * (1 - cost / (2 accept)): higher is better.
    [[nodiscard]] double score_of(const Detection& d) const;
    /// How far the part at `pose` reaches under the support plane (depth_under), or
    /// -infinity without one; a pose reaching more than support_margin_mm is not possible.
    [[nodiscard]] double under_support(int model, const Pose& pose) const;
    /// rest_on() the support plane, when there is one.
    [[nodiscard]] Pose lifted(int model, const Pose& pose) const;

    std::vector<PartModel> models_;
    std::vector<View> views_;
    Intrinsics cam_;
    MatchParams p_;
    DirectionalChamfer dt_;
    const std::atomic<bool>* cancel_ = nullptr;
    ConstByteView white_;
    [[nodiscard]] bool cancelled() const { return cancel_ && cancel_->load(std::memory_order_relaxed); }
};

} // namespace rfcam::pose
