// SPDX-License-Identifier: MIT
// Template rendering, hypothesis search, suppression and pose refinement.
#include "rfcam/pose/matcher.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>

namespace rfcam::pose {

namespace {

double ms_since(std::chrono::steady_clock::time_point t) {
    return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
}

/// A rotation vector of `rad` about camera or part axis 0 (x), 1 (y) or 2 (z).
V3 about_axis(int axis, double rad) {
    V3 w;
    (axis == 0 ? w.x : axis == 1 ? w.y : w.z) = rad;
    return w;
}

double wrap360(double a) {
    a = std::fmod(a, 360.0);
    return a < 0 ? a + 360.0 : a;
}

/// Image segments of rendered model edge points: the points are drawn into a
/// label map with the 8-LED ring's label nearest to their normal and fitted
/// as the image's edges are.
std::vector<Segment> model_segments(const std::vector<ModelEdgePoint>& pts, const Intrinsics& cam, const LineFitParams& lp,
                                    Plane<std::uint8_t>& scratch) {
    static const Rig ring = Rig::regular(8);
    if (scratch.width() != cam.width || scratch.height() != cam.height) scratch.resize(cam.width, cam.height, 0);
    for (const auto& e : pts)
        scratch.at(static_cast<int>(e.x), static_cast<int>(e.y)) =
            static_cast<std::uint8_t>(1 + ring.nearest_led(angle_of(Vec2{e.nx, e.ny})));
    auto segs = fit_segments(scratch.view(), ring, lp);
    for (const auto& e : pts) scratch.at(static_cast<int>(e.x), static_cast<int>(e.y)) = 0;
    return segs;
}

} // namespace

std::string Matcher::add_model(const PartModel& model, const Intrinsics& camera, const MatchParams& params) {
    if (auto err = model.validate(); !err.empty()) return err;
    if (!camera.valid()) return "invalid camera intrinsics";
    if (params.depths_mm.empty() || params.tilt_steps < 1) return "no template depths or tilts";
    if (models_.empty()) cam_ = camera, p_ = params;
    const int mi = static_cast<int>(models_.size());
    models_.push_back(model);
    Plane<std::uint8_t> scratch;
    std::vector<ModelEdgePoint> pts;
    const int n = params.tilt_steps;
    for (double depth : params.depths_mm)
        for (int ia = 0; ia < n; ++ia)
            for (int ib = 0; ib < n; ++ib) {
                const double a = n == 1 ? 0.0 : model.tilt_a_deg * (2.0 * ia / (n - 1) - 1.0);
                const double b = n == 1 ? 0.0 : model.tilt_b_deg * (2.0 * ib / (n - 1) - 1.0);
                View v;
                v.model = mi;
                v.depth = depth;
                // Camera looking down: camera = world rotated by 180 degrees about x.
                v.R = rot_x(kPi) * rot_y(b / kDegPerRad) * rot_x(a / kDegPerRad) * model.rest;
                Pose pose{v.R, {0.0, 0.0, depth}};
                render_model_edges(model, pose, cam_, params.ring_radius_mm, pts);
                auto segs = model_segments(pts, cam_, params.lines, scratch);
                if (segs.empty()) continue;
                for (Segment& s : segs) {
                    s.x0 -= cam_.cx, s.x1 -= cam_.cx, s.y0 -= cam_.cy, s.y1 -= cam_.cy;
                    v.total_len += s.length();
                    const int k = std::max(1, static_cast<int>(std::ceil(s.length() / params.piece_px)));
                    for (int i = 0; i < k; ++i) {
                        const double f0 = double(i) / k, f1 = double(i + 1) / k;
                        Piece pc{s.x0 + f0 * (s.x1 - s.x0), s.y0 + f0 * (s.y1 - s.y0), s.x0 + f1 * (s.x1 - s.x0),
                                 s.y0 + f1 * (s.y1 - s.y0), s.normal_deg, s.length() / k};
                        v.pieces.push_back(pc);
                    }
                }
                std::sort(v.pieces.begin(), v.pieces.end(), [](const Piece& x, const Piece& y) { return x.len > y.len; });
                v.segs = std::move(segs);
                std::vector<int> order(v.segs.size());
                for (std::size_t i = 0; i < order.size(); ++i) order[i] = static_cast<int>(i);
                std::sort(order.begin(), order.end(), [&](int x, int y) { return v.segs[static_cast<std::size_t>(x)].length() > v.segs[static_cast<std::size_t>(y)].length(); });
                order.resize(std::min<std::size_t>(order.size(), static_cast<std::size_t>(std::max(1, params.anchors))));
                v.anchors = order;
                views_.push_back(std::move(v));
            }
    return {};
}

void Matcher::probes(int model, const Pose& pose, std::vector<Probe>& out, bool coarse) const {
    // Coarse: rendered at half resolution (a quarter of the rays; its edge
    // pixels lie up to 2 px inside the outline, good enough to converge from
    // a template). Twice the ring radius keeps the internal edges' threshold f r.
    Intrinsics cam = cam_;
    if (coarse) {
        cam.width = cam_.width / 2, cam.height = cam_.height / 2, cam.f = cam_.f / 2;
        cam.cx = (cam_.cx - 0.5) / 2, cam.cy = (cam_.cy - 0.5) / 2;
    }
    std::vector<ModelEdgePoint> pts;
    render_model_edges(models_[static_cast<std::size_t>(model)], pose, cam, (coarse ? 2 : 1) * p_.ring_radius_mm, pts);
    probes_of(pts, out);
}

void Matcher::probes_of(const std::vector<ModelEdgePoint>& pts, std::vector<Probe>& out) {
    out.clear();
    const std::size_t stride = std::max<std::size_t>(1, pts.size() / 300);
    for (std::size_t i = 0; i < pts.size(); i += stride) out.push_back({pts[i].local, pts[i].local_normal});
}

bool Matcher::probe_at(const Probe& q, const Pose& pose, double& u, double& v, double& dt) const {
    const V3 X = pose.apply(q.local);
    if (X.z <= 1.0) return false;
    cam_.project(X, u, v);
    const V3 n = pose.R.apply(q.local_normal);
    const double nx = n.x - X.x / X.z * n.z, ny = n.y - X.y / X.z * n.z;
    dt = dt_.dt_at(dt_.channel_of(std::atan2(ny, nx) * kDegPerRad), u, v);
    return true;
}

double Matcher::probe_cost(const std::vector<Probe>& pr, const Pose& pose, double* coverage, double cap) const {
    if (cap <= 0.0) cap = p_.point_cap_px;
    if (pr.empty()) return cap;
    double sum = 0;
    int good = 0;
    for (const Probe& q : pr) {
        double u, v, dt;
        // Capped: an edge the camera did not see (no shadow under a pixel wide) costs the cap, not tau.
        const double c = probe_at(q, pose, u, v, dt) ? std::min(cap, dt) : cap;
        sum += c;
        if (c < p_.matched_px) ++good;
    }
    if (coverage) *coverage = double(good) / static_cast<double>(pr.size());
    return sum / static_cast<double>(pr.size());
}

Pose Matcher::refine(int model, Pose pose, int rounds) const {
    std::vector<Probe> pr;
    for (int round = 0; round < rounds && !cancelled(); ++round) {
        probes(model, pose, pr, false);
        if (pr.empty()) return pose;
        // The first round with a wider cap: points further off still pull (a
        // capped point is flat), so a pose a few pixels out reaches the basin.
        const double cap = round == 0 ? std::max(p_.point_cap_px, p_.refine_first_cap_px) : p_.point_cap_px;
        double best = probe_cost(pr, pose, nullptr, cap);
        if (round > 0 && best > 1.5 * p_.accept_cost_px) return pose; // hopeless: not worth more rounds
        // Coordinate descent: translation x, y, z (mm) and a small rotation about the camera axes (deg).
        // Rotations also about the part's own axes (k = 6..8): a spin about a
        // long axis is one move there, three in camera axes.
        // With a support plane, a move may not take the part (further) through it.
        double under = under_support(model, pose);
        double st[9] = {1.5, 1.5, 5.0, 3.0, 3.0, 2.0, 4.0, 4.0, 4.0};
        const double stop[9] = {0.05, 0.05, 0.15, 0.05, 0.05, 0.05, 0.05, 0.05, 0.05};
        for (int iter = 0; iter < 80; ++iter) {
            bool improved = false;
            for (int k = 0; k < 9; ++k)
                for (double sgn : {1.0, -1.0}) {
                    Pose c = pose;
                    const double d = sgn * st[k];
                    if (k == 0) c.t.x += d;
                    else if (k == 1) c.t.y += d;
                    else if (k == 2) c.t = c.t * ((c.t.z + d) / c.t.z); // along the ray: the image stays, the scale changes
                    else if (k < 6) // about the part's origin, in camera axes
                        c.R = orthonormalized(rot_vec(about_axis(k - 3, d / kDegPerRad)) * c.R);
                    else
                        c.R = orthonormalized(c.R * rot_vec(about_axis(k - 6, d / kDegPerRad)));
                    const double u = under_support(model, c);
                    if (u > p_.support_margin_mm && u >= under) continue;
                    const double cost = probe_cost(pr, c, nullptr, cap);
                    if (cost < best - 1e-9) {
                        best = cost, pose = c, improved = true, under = u;
                        break;
                    }
                }
            if (!improved) {
                bool any = false;
                for (int k = 0; k < 9; ++k) {
                    st[k] *= 0.5;
                    any = any || st[k] >= stop[k];
                }
                if (!any) break;
            }
        }
    }
    return pose;
}

Pose Matcher::lifted(int model, const Pose& pose) const {
    return p_.use_support ? rest_on(models_[static_cast<std::size_t>(model)], pose, p_.support) : pose;
}

int Matcher::model_index(const std::string& name) const {
    const auto it = std::find_if(models_.begin(), models_.end(), [&](const PartModel& m) { return m.name == name; });
    return it == models_.end() ? -1 : static_cast<int>(it - models_.begin());
}

double Matcher::under_support(int model, const Pose& pose) const {
    if (!p_.use_support) return -std::numeric_limits<double>::infinity();
    return depth_under(models_[static_cast<std::size_t>(model)], pose, p_.support);
}

void white_image(ColorView m1, ColorView m2, Plane<std::uint8_t>& out) {
    out.resize(std::max(0, m1.width), std::max(0, m1.height), 0);
    if (m1.empty()) return;
    const bool both = !m2.empty() && m2.width == m1.width && m2.height == m1.height;
    for (int y = 0; y < m1.height; ++y)
        for (int x = 0; x < m1.width; ++x) {
            std::uint8_t r1, g1, b1, r2 = 0, g2 = 0, b2 = 0;
            m1.rgb(x, y, r1, g1, b1);
            if (both) m2.rgb(x, y, r2, g2, b2);
            const int sum = r1 + g1 + b1 + r2 + g2 + b2, n = both ? 6 : 3;
            out.at(x, y) = static_cast<std::uint8_t>((sum + n / 2) / n);
        }
}

namespace {

/// Ranks 0..n-1 of the values, ties sharing their mean rank.
void ranks_of(const std::vector<double>& v, std::vector<double>& r) {
    const std::size_t n = v.size();
    std::vector<std::size_t> order(n);
    for (std::size_t i = 0; i < n; ++i) order[i] = i;
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[a] < v[b]; });
    r.assign(n, 0.0);
    for (std::size_t i = 0; i < n;) {
        std::size_t j = i;
        while (j + 1 < n && v[order[j + 1]] == v[order[i]]) ++j;
        const double mean = 0.5 * static_cast<double>(i + j);
        for (std::size_t k = i; k <= j; ++k) r[order[k]] = mean;
        i = j + 1;
    }
}

double pearson(const std::vector<double>& a, const std::vector<double>& b) {
    const double n = static_cast<double>(a.size());
    double ma = 0, mb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) ma += a[i], mb += b[i];
    ma /= n, mb /= n;
    double sab = 0, saa = 0, sbb = 0;
    for (std::size_t i = 0; i < a.size(); ++i) {
        const double da = a[i] - ma, db = b[i] - mb;
        sab += da * db, saa += da * da, sbb += db * db;
    }
    return saa > 0 && sbb > 0 ? sab / std::sqrt(saa * sbb) : 0.0;
}

} // namespace

double Matcher::shading_agreement(int model, const Pose& pose) const {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    if (white_.empty() || white_.width != cam_.width || white_.height != cam_.height) return nan;
    std::vector<ModelSurfacePoint> sp;
    render_model_surface(models_[static_cast<std::size_t>(model)], pose, cam_, sp);
    std::vector<double> pred, seen;
    for (const ModelSurfacePoint& p : sp) {
        if (!p.interior) continue;
        const std::uint8_t c = white_.at(p.x, p.y);
        if (c == 255) continue; // clipped: its order says nothing
        pred.push_back(p.facing);
        seen.push_back(c);
    }
    if (pred.size() < 50) return nan;
    std::vector<double> ra, rb;
    ranks_of(pred, ra);
    ranks_of(seen, rb);
    return pearson(ra, rb);
}

double Matcher::score_of(const Detection& d) const { return d.coverage * (1.0 - d.cost_px / (2.0 * p_.accept_cost_px)); }

void Matcher::evaluate(int model, const Pose& pose, double& cost_px, double& coverage) const {
    std::vector<Probe> pr;
    probes(model, pose, pr, false);
    cost_px = probe_cost(pr, pose, &coverage);
}

std::string Matcher::detect(ConstByteView labels, const Rig& rig, std::vector<Detection>& out, MatchStats* stats) {
    out.clear();
    MatchStats st;
    if (views_.empty()) return "no models";
    if (labels.width != cam_.width || labels.height != cam_.height)
        return "edge map is " + std::to_string(labels.width) + "x" + std::to_string(labels.height) + ", the camera " +
               std::to_string(cam_.width) + "x" + std::to_string(cam_.height);
    auto t0 = std::chrono::steady_clock::now();
    const std::vector<Segment> segs = fit_segments(labels, rig, p_.lines);
    st.image_segments = static_cast<int>(segs.size());
    st.ms_lines = ms_since(t0);
    if (stats) *stats = st;
    if (segs.empty()) return {};
    static const std::string kCancelled = "cancelled";
    if (cancelled()) return kCancelled;
    t0 = std::chrono::steady_clock::now();
    dt_.build(segs, cam_.width, cam_.height, p_.chamfer);
    st.ms_transform = ms_since(t0);

    // Hypotheses: a template anchor segment on an image segment.
    t0 = std::chrono::steady_clock::now();
    const bool directed = p_.chamfer.directed;
    std::vector<Hyp> hyps;
    std::vector<Piece> rot;
    std::vector<int> chan;
    for (int vi = 0; vi < static_cast<int>(views_.size()); ++vi) {
        if (cancelled()) return kCancelled;
        const View& v = views_[static_cast<std::size_t>(vi)];
        const double limit = p_.coarse_cost_px * v.total_len;
        for (int ai : v.anchors) {
            const Segment& a = v.segs[static_cast<std::size_t>(ai)];
            const double la = a.length();
            for (const Segment& g : segs) {
                const double lg = g.length();
                if (lg < 0.35 * la) continue;
                double psis[2];
                int np = 0;
                if (directed && g.directed) psis[np++] = g.normal_deg - a.normal_deg;
                else psis[np++] = g.normal_deg - a.normal_deg, psis[np++] = g.normal_deg - a.normal_deg + 180.0;
                for (int ip = 0; ip < np; ++ip) {
                    const double psi = wrap360(psis[ip]);
                    const double cs = std::cos(psi / kDegPerRad), sn = std::sin(psi / kDegPerRad);
                    rot.resize(v.pieces.size());
                    for (std::size_t i = 0; i < v.pieces.size(); ++i) {
                        const Piece& pc = v.pieces[i];
                        rot[i] = {cs * pc.x0 - sn * pc.y0, sn * pc.x0 + cs * pc.y0, cs * pc.x1 - sn * pc.y1,
                                  sn * pc.x1 + cs * pc.y1, wrap360(pc.normal_deg + psi), pc.len};
                    }
                    chan.resize(rot.size());
                    const std::size_t np2 = rot.size();
                    for (std::size_t i = 0; i < np2; ++i) chan[i] = dt_.channel_of(rot[i].normal_deg);
                    // The anchor's midpoint, rotated; the image segment's midpoint and direction.
                    const double amx = 0.5 * (a.x0 + a.x1), amy = 0.5 * (a.y0 + a.y1);
                    const double mx = cs * amx - sn * amy, my = sn * amx + cs * amy;
                    const double gx = 0.5 * (g.x0 + g.x1), gy = 0.5 * (g.y0 + g.y1);
                    const double tx = (g.x1 - g.x0) / lg, ty = (g.y1 - g.y0) / lg;
                    const double range = 0.5 * std::abs(lg - la);
                    for (double s = -range; s <= range + 1e-9; s += p_.slide_step_px) {
                        const double px = gx - mx + s * tx, py = gy - my + s * ty;
                        ++st.hypotheses;
                        double acc = 0;
                        bool ok = true;
                        for (std::size_t i = 0; i < np2 && ok; ++i) {
                            const Piece& r = rot[i];
                            double sum;
                            int n;
                            if (!dt_.line_sum(chan[i], r.x0 + px, r.y0 + py, r.x1 + px, r.y1 + py, sum, n)) ok = false;
                            else acc += std::min(p_.point_cap_px, sum / n) * r.len; // a missing piece costs the cap
                            if (acc > limit) ok = false;
                        }
                        if (ok) hyps.push_back({acc / v.total_len, vi, psi, px, py});
                    }
                }
            }
        }
    }
    std::sort(hyps.begin(), hyps.end(), [](const Hyp& x, const Hyp& y) { return x.cost < y.cost; });
    // Suppression: near a better hypothesis, only those of another template
    // view or in-plane angle survive, up to per_site of them.
    std::vector<Hyp> kept;
    for (const Hyp& h : hyps) {
        int near = 0;
        bool same = false;
        for (const Hyp& k : kept)
            if (std::hypot(k.px - h.px, k.py - h.py) < p_.nms_px) {
                ++near;
                const double dpsi = std::abs(std::remainder(k.psi_deg - h.psi_deg, 360.0));
                if (dpsi < 10.0 && k.view == h.view) same = true;
            }
        if (near < p_.per_site && !same) kept.push_back(h);
        if (static_cast<int>(kept.size()) >= p_.max_candidates) break;
    }
    st.candidates = static_cast<int>(kept.size());
    st.ms_search = ms_since(t0);

    // 6-DOF poses, refined.
    t0 = std::chrono::steady_clock::now();
    std::vector<Detection> found;
    // A pose through the floor the parts rest on cannot be a part's.
    auto possible = [&](int model, const Pose& pose) { return under_support(model, pose) <= p_.support_margin_mm; };
    for (const Hyp& h : kept) {
        if (cancelled()) return kCancelled;
        const View& v = views_[static_cast<std::size_t>(h.view)];
        const V3 ray = normalized(V3{(h.px - cam_.cx) / cam_.f, (h.py - cam_.cy) / cam_.f, 1.0});
        const M3 toward = rot_between(V3{0, 0, 1}, ray);
        Pose pose{toward * rot_z(h.psi_deg / kDegPerRad) * v.R, ray * v.depth};
        // A first round for every candidate; the rest for the promising ones.
        pose = refine(v.model, pose, 1);
        double c0, cov0;
        evaluate(v.model, pose, c0, cov0);
        if (c0 > 1.5 * p_.accept_cost_px) continue;
        pose = refine(v.model, pose, p_.refine_rounds - 1);
        Detection d;
        d.model = models_[static_cast<std::size_t>(v.model)].name;
        d.pose = pose;
        evaluate(v.model, pose, d.cost_px, d.coverage);
        // Depth and tilt trade off in a silhouette: restart nearer and farther,
        // keep the best possible one (one through the floor gives way to any).
        bool ok = possible(v.model, d.pose);
        if (d.cost_px <= p_.accept_cost_px || !ok)
            for (double f : {0.97, 1.03}) {
                if (cancelled()) return kCancelled;
                Pose q = pose;
                q.t = q.t * f;
                q = refine(v.model, q, p_.refine_rounds);
                double c, cov;
                evaluate(v.model, q, c, cov);
                if ((c < d.cost_px || !ok) && possible(v.model, q)) d.pose = q, d.cost_px = c, d.coverage = cov, ok = true;
            }
        if (d.cost_px > p_.accept_cost_px || d.coverage < p_.min_coverage || !ok) continue;
        d.score = score_of(d);
        found.push_back(std::move(d));
    }
    if (cancelled()) return kCancelled; // a refinement cut short must not be returned
    auto by_score = [](const Detection& x, const Detection& y) { return x.score > y.score; };
    std::sort(found.begin(), found.end(), by_score);
    auto suppress = [&](std::vector<Detection>& ds) {
        std::vector<Detection> survivors;
        for (Detection& d : ds) {
            bool near = false;
            for (const Detection& k : survivors)
                if (norm(k.pose.t - d.pose.t) < p_.nms_mm) near = true;
            if (!near) survivors.push_back(std::move(d));
        }
        ds = std::move(survivors);
    };
    suppress(found);
    // A silhouette's local minima: the same outline from a part spun the
    // other way about one of its axes (a square flange at +20 or -20
    // degrees) or end for end. Each survivor restarts turned about its own
    // axes (and by a half turn); a restart is refined further only when its first
    // round comes near (or, with the shading check, agrees better), and the
    // best pose stays: the lowest cost, or one the shading check picks (below).
    if (p_.restart_deg > 0.0) {
        struct Alt {
            Pose pose;
            double cost, coverage, rho;
        };
        std::vector<Alt> alts;
        const bool shading = p_.shading_margin_px > 0.0 && !white_.empty();
        for (Detection& d : found) {
            const int mi = model_index(d.model);
            const PartModel& model = models_[static_cast<std::size_t>(mi)];
            const double nan = std::numeric_limits<double>::quiet_NaN();
            alts.assign(1, {d.pose, d.cost_px, d.coverage, shading ? shading_agreement(mi, d.pose) : nan});
            double lowest = d.cost_px;
            // Starts turned about each of the part's own axes; a start is
            // refined to the end when its first round comes near the best,
            // or near the pose it started from.
            auto restart = [&](const Pose& from, double from_cost, std::initializer_list<double> degs) {
                for (int axis = 0; axis < 3; ++axis)
                    for (double deg : degs) {
                        if (cancelled()) return;
                        // Turned about its own centre, a part lying on the floor
                        // reaches through it: the start is set back on it.
                        Pose q = lifted(mi, Pose{orthonormalized(from.R * rot_vec(about_axis(axis, deg / kDegPerRad))), from.t});
                        q = refine(mi, q, 1);
                        double c, cov;
                        evaluate(mi, q, c, cov);
                        // Refined on when its first round comes near in cost, or,
                        // with the shading check, when its shading already agrees
                        // clearly better than the detection's: a basin the outline
                        // alone would not look into.
                        if (c > std::max(lowest, from_cost) + p_.restart_margin_px &&
                            !(shading && c <= 1.5 * p_.accept_cost_px && std::isfinite(alts[0].rho) &&
                              shading_agreement(mi, q) > alts[0].rho + p_.shading_gain))
                            continue;
                        q = refine(mi, q, p_.refine_rounds);
                        evaluate(mi, q, c, cov);
                        if (c > p_.accept_cost_px || cov < p_.min_coverage || !possible(mi, q)) continue;
                        alts.push_back({q, c, cov, shading ? shading_agreement(mi, q) : nan});
                        lowest = std::min(lowest, c);
                    }
            };
            const double r = p_.restart_deg;
            // With the shading check, also at half the angle: a tilt of about
            // 10 degrees changes the outline little and the shading clearly.
            if (shading) restart(d.pose, d.cost_px, {-2.0 * r, -r, -0.5 * r, 0.5 * r, r, 2.0 * r, 180.0});
            else restart(d.pose, d.cost_px, {-2.0 * r, -r, r, 2.0 * r, 180.0});
            if (cancelled()) return kCancelled;
            auto lowest_cost = [&] {
                std::size_t best = 0;
                for (std::size_t i = 1; i < alts.size(); ++i)
                    if (alts[i].cost < alts[best].cost) best = i;
                return best;
            };
            // The alternative whose shading agrees better than the best's by
            // more than shading_gain, the most (within `margin` of its cost), or none.
            auto agreeing = [&](std::size_t best, double margin) {
                std::size_t pick = alts.size();
                for (std::size_t i = 0; i < alts.size(); ++i) {
                    if (i == best || alts[i].cost > alts[best].cost + margin || !std::isfinite(alts[i].rho)) continue;
                    if (std::isfinite(alts[best].rho) && alts[i].rho <= alts[best].rho + p_.shading_gain) continue;
                    if (rotation_error_deg(model, alts[i].pose.R, alts[best].pose.R) < 5.0) continue; // the same pose
                    if (pick == alts.size() || alts[i].rho > alts[pick].rho) pick = i;
                }
                return pick;
            };
            std::size_t best = lowest_cost();
            if (shading) {
                // The lowest cost stays, unless a pose nearly as good (within
                // shading_margin_px) agrees clearly better with the shading:
                // a part spun the other way has the same silhouette, but not
                // the same light on its faces. An agreeing pose further off in
                // cost is a basin the descent did not reach the bottom of:
                // its own restarts, at half the angles, look around it.
                if (const std::size_t far = agreeing(best, std::numeric_limits<double>::infinity());
                    far < alts.size() && alts[far].cost > alts[best].cost + p_.shading_margin_px) {
                    const Alt from = alts[far];
                    restart(from.pose, from.cost, {-0.5 * r, 0.5 * r});
                    if (cancelled()) return kCancelled;
                    best = lowest_cost();
                }
                // Within the margin, the outline's cost less shading_weight_px
                // per unit of agreement decides; then a pose that agrees better
                // by more than the gain still wins.
                if (p_.shading_weight_px > 0.0 && std::isfinite(alts[best].rho)) {
                    const double top = alts[best].cost + p_.shading_margin_px;
                    auto value = [&](const Alt& a) { return a.cost - p_.shading_weight_px * a.rho; };
                    std::size_t pick = best;
                    for (std::size_t i = 0; i < alts.size(); ++i)
                        if (alts[i].cost <= top && std::isfinite(alts[i].rho) && value(alts[i]) < value(alts[pick])) pick = i;
                    best = pick;
                }
                if (const std::size_t pick = agreeing(best, p_.shading_margin_px); pick < alts.size()) best = pick;
            }
            d.pose = alts[best].pose, d.cost_px = alts[best].cost, d.coverage = alts[best].coverage;
            d.score = score_of(d);
        }
        std::sort(found.begin(), found.end(), by_score);
        suppress(found);
    }
    // Edges explain one part each. Best first, a detection's edge points on
    // the outline of one already returned (within claim_px) are not its
    // matches: recounted without them its coverage must still reach
    // min_coverage, or it is that outline matched again (a duplicate, or a
    // covered part posed onto its neighbour's edges).
    Plane<std::uint8_t> claimed;
    if (p_.claim_px > 0.0) claimed.resize(cam_.width, cam_.height, 0);
    std::vector<Probe> pr;
    std::vector<ModelEdgePoint> pts;
    for (Detection& d : found) {
        if (d.score < p_.min_score) continue;
        // The model's edges at the pose, rendered once: the claim's probes,
        // the matched segments and the outline it claims.
        const int mi = model_index(d.model);
        render_model_edges(models_[static_cast<std::size_t>(mi)], d.pose, cam_, p_.ring_radius_mm, pts);
        if (p_.claim_px > 0.0) {
            probes_of(pts, pr);
            int own = 0;
            for (const Probe& q : pr) {
                double u, v, dt;
                if (!probe_at(q, d.pose, u, v, dt) || dt >= p_.matched_px) continue;
                const int iu = static_cast<int>(std::lround(u)), iv = static_cast<int>(std::lround(v));
                own += iu < 0 || iv < 0 || iu >= cam_.width || iv >= cam_.height || !claimed.at(iu, iv);
            }
            if (pr.empty() || double(own) < p_.min_coverage * static_cast<double>(pr.size())) continue;
        }
        d.x_mm = d.pose.t.x, d.y_mm = d.pose.t.y, d.z_mm = d.pose.t.z;
        to_rpy_deg(d.pose.R, d.roll_deg, d.pitch_deg, d.yaw_deg);
        // The matched edges: the model's segments at the pose whose cost is low.
        Plane<std::uint8_t> scratch;
        for (const Segment& s : model_segments(pts, cam_, p_.lines, scratch)) {
            double sum;
            int n;
            if (dt_.line_sum(dt_.channel_of(s.normal_deg), s.x0, s.y0, s.x1, s.y1, sum, n) && sum / n < p_.matched_px) d.matched.push_back(s);
        }
        if (p_.claim_px > 0.0) {
            const int r = static_cast<int>(std::ceil(p_.claim_px));
            for (const ModelEdgePoint& e : pts)
                for (int dy = -r; dy <= r; ++dy)
                    for (int dx = -r; dx <= r; ++dx) {
                        const int x = static_cast<int>(std::lround(e.x)) + dx, y = static_cast<int>(std::lround(e.y)) + dy;
                        if (x >= 0 && y >= 0 && x < cam_.width && y < cam_.height && dx * dx + dy * dy <= p_.claim_px * p_.claim_px)
                            claimed.at(x, y) = 1;
                    }
        }
        out.push_back(std::move(d));
        if (static_cast<int>(out.size()) >= p_.max_detections) break;
    }
    st.ms_refine = ms_since(t0);
    if (stats) *stats = st;
    return {};
}

} // namespace rfcam::pose
