// SPDX-License-Identifier: MIT
// Part models: the built-in parts, ray casting and rendering of their depth edges.
#include "rfcam/pose/model.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>

namespace rfcam::pose {

namespace {

bool finite_pos(double v) { return std::isfinite(v) && v > 0.0; }

Primitive box(V3 c, V3 half) { return {Primitive::Kind::Box, c, M3{}, half}; }
Primitive cylinder(V3 c, double r, double hl) { return {Primitive::Kind::Cylinder, c, M3{}, {r, 0.0, hl}}; }

std::vector<PartModel> make_builtin() {
    std::vector<PartModel> v;
    {
        // The `bin` scene's part: a shaft (r 11, 68 mm long) with a square
        // flange (38 x 38 x 9 mm) on one end; origin at the shaft's centre,
        // z along the shaft toward the flange. Lies on its side in a bin.
        PartModel m;
        m.name = "flange-shaft";
        m.prims = {cylinder({0, 0, 0}, 11, 34), box({0, 0, 34 + 4.5}, {19, 19, 4.5})};
        for (int k = 0; k < 4; ++k) m.symmetries.push_back(rot_z(k * kPi / 2));
        m.rest = rot_x(kPi / 2);
        m.tilt_a_deg = 20.0; // the shaft's elevation
        m.tilt_b_deg = 26.0; // the flange's spin about the shaft
        v.push_back(m);
    }
    {
        // An L bracket: a 60 x 28 x 6 mm plate and a 30 mm leg up at one end.
        PartModel m;
        m.name = "l-bracket";
        m.prims = {box({0, 0, 0}, {30, 14, 3}), box({27, 0, 18}, {3, 14, 15})};
        m.symmetries = {M3{}};
        m.rest = M3{};
        m.tilt_a_deg = m.tilt_b_deg = 16.0;
        v.push_back(m);
    }
    {
        // A flat T: a 72 x 14 mm bar and a 12 x 40 mm stem, 10 mm thick.
        PartModel m;
        m.name = "t-bar";
        m.prims = {box({0, 0, 0}, {36, 7, 5}), box({0, -27, 0}, {6, 20, 5})};
        m.symmetries = {M3{}, rot_y(kPi)};
        m.rest = M3{};
        m.tilt_a_deg = m.tilt_b_deg = 16.0;
        v.push_back(m);
    }
    return v;
}

/// Ray (origin o, direction d, both primitive-local) against a primitive; t
/// along d; `n` the outward normal of the face hit (primitive-local, unit).
bool hit(const Primitive& p, V3 o, V3 d, double& t, V3& n) {
    constexpr double kTiny = 1e-12;
    if (p.kind == Primitive::Kind::Box) {
        double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
        const double oo[3] = {o.x, o.y, o.z}, dd[3] = {d.x, d.y, d.z}, hh[3] = {p.half.x, p.half.y, p.half.z};
        int face = 0;
        double side = 1.0;
        for (int k = 0; k < 3; ++k) {
            if (std::abs(dd[k]) < kTiny) {
                if (std::abs(oo[k]) > hh[k]) return false;
                continue;
            }
            double t1 = (-hh[k] - oo[k]) / dd[k], t2 = (hh[k] - oo[k]) / dd[k];
            // Entering through the face on the side the ray comes from.
            const double s = dd[k] > 0 ? -1.0 : 1.0;
            if (t1 > t2) std::swap(t1, t2);
            if (t1 > tmin) tmin = t1, face = k, side = s;
            tmax = std::min(tmax, t2);
        }
        if (tmin > tmax || tmin <= 1.0) return false;
        t = tmin;
        n = V3{face == 0 ? side : 0.0, face == 1 ? side : 0.0, face == 2 ? side : 0.0};
        return true;
    }
    const double r = p.half.x, hl = p.half.z;
    double best = std::numeric_limits<double>::infinity();
    const double a = d.x * d.x + d.y * d.y;
    if (a > kTiny) {
        const double b = 2.0 * (o.x * d.x + o.y * d.y), c = o.x * o.x + o.y * o.y - r * r;
        const double disc = b * b - 4 * a * c;
        if (disc >= 0.0) {
            const double ts = (-b - std::sqrt(disc)) / (2 * a);
            if (ts > 1.0 && std::abs(o.z + ts * d.z) <= hl) {
                best = ts;
                const V3 q = o + d * ts;
                n = V3{q.x / r, q.y / r, 0.0};
            }
        }
    }
    if (std::abs(d.z) > kTiny)
        for (double s : {-1.0, 1.0}) {
            if (d.z * s >= 0.0) continue;
            const double tc = (s * hl - o.z) / d.z;
            const V3 q = o + d * tc;
            if (tc > 1.0 && tc < best && q.x * q.x + q.y * q.y <= r * r) best = tc, n = V3{0.0, 0.0, s};
        }
    if (!std::isfinite(best)) return false;
    t = best;
    return true;
}

} // namespace

std::string PartModel::validate() const {
    if (name.empty()) return "model has no name";
    if (prims.empty()) return "model '" + name + "' has no primitives";
    for (const Primitive& p : prims) {
        const bool ok = p.kind == Primitive::Kind::Box ? finite_pos(p.half.x) && finite_pos(p.half.y) && finite_pos(p.half.z)
                                                       : finite_pos(p.half.x) && finite_pos(p.half.z);
        if (!ok) return "model '" + name + "': primitive sizes must be positive and finite";
        if (!std::isfinite(p.center.x) || !std::isfinite(p.center.y) || !std::isfinite(p.center.z) ||
            norm(p.center) > 1e4)
            return "model '" + name + "': primitive centre must be finite (within 10 m)";
        if (std::max({p.half.x, p.half.y, p.half.z}) > 1e4) return "model '" + name + "': primitive larger than 10 m";
        if (rotation_angle_deg(p.rot.transposed() * p.rot, M3{}) > 1e-3) return "model '" + name + "': rotation not orthonormal";
    }
    if (!(tilt_a_deg >= 0 && tilt_a_deg <= 60 && tilt_b_deg >= 0 && tilt_b_deg <= 60))
        return "model '" + name + "': tilts must be within 0..60 degrees";
    return {};
}

double PartModel::radius() const {
    double r = 0.0;
    for (const Primitive& p : prims) {
        const double e = p.kind == Primitive::Kind::Box ? norm(p.half) : std::hypot(p.half.x, p.half.z);
        r = std::max(r, norm(p.center) + e);
    }
    return r;
}

const std::vector<PartModel>& builtin_models() {
    static const std::vector<PartModel> models = make_builtin();
    return models;
}

const PartModel* find_builtin_model(std::string_view name) {
    for (const PartModel& m : builtin_models())
        if (m.name == name) return &m;
    return nullptr;
}

double depth_under(const PartModel& model, const Pose& pose, const SupportPlane& plane) {
    double under = -1e300;
    for (const Primitive& p : model.prims) {
        // The primitive's lowest point along the normal: its centre's height
        // less its half extent along the normal.
        const M3 r = pose.R * p.rot; // primitive -> camera
        const V3 n = r.apply_t(plane.normal); // the normal in primitive coordinates
        const double h = dot(plane.normal, pose.apply(p.center));
        const double reach = p.kind == Primitive::Kind::Box
                                 ? std::abs(n.x) * p.half.x + std::abs(n.y) * p.half.y + std::abs(n.z) * p.half.z
                                 : std::abs(n.z) * p.half.z + p.half.x * std::sqrt(std::max(0.0, 1.0 - n.z * n.z));
        under = std::max(under, plane.offset_mm - (h - reach));
    }
    return under;
}

Pose rest_on(const PartModel& model, Pose pose, const SupportPlane& plane) {
    const double under = depth_under(model, pose, plane);
    // Scaling t by f moves every point of the part by (f - 1) t, which raises
    // it along the normal by (f - 1) dot(normal, t).
    const double along = dot(plane.normal, pose.t);
    if (!(under > 0.0) || !(std::abs(along) > 1e-6)) return pose;
    const double f = 1.0 + under / along;
    if (f > 0.0) pose.t = pose.t * f;
    return pose;
}

bool raycast(const PartModel& model, const Pose& pose, V3 ray, double& depth_mm, V3* normal) {
    // Into part coordinates: o = R^T (0 - t), d = R^T ray.
    const V3 o = pose.R.apply_t(-pose.t), d = pose.R.apply_t(ray);
    double best = std::numeric_limits<double>::infinity();
    V3 best_n;
    for (const Primitive& p : model.prims) {
        const V3 lo = p.rot.apply_t(o - p.center), ld = p.rot.apply_t(d);
        double t;
        V3 n;
        if (hit(p, lo, ld, t, n) && t < best) best = t, best_n = p.rot.apply(n);
    }
    if (!std::isfinite(best)) return false;
    depth_mm = best * ray.z;
    if (normal) *normal = pose.R.apply(best_n);
    return true;
}

double rotation_error_deg(const PartModel& model, const M3& estimate, const M3& truth) {
    double best = rotation_angle_deg(estimate, truth);
    for (const M3& s : model.symmetries) best = std::min(best, rotation_angle_deg(estimate, truth * s));
    return best;
}

namespace {

/// The pixels (inclusive, clipped to the image) the part at `pose` may cover:
/// the projected corners of each primitive's bounding box (a convex solid
/// projects inside the hull of its box's corners), a pixel more on each side.
/// False when nothing is in view or the part reaches behind the camera.
bool screen_box(const PartModel& model, const Pose& pose, const Intrinsics& cam, int& x0, int& x1, int& y0, int& y1) {
    const double rb = model.radius();
    if (!(pose.t.z - rb > 1.0)) return false;
    double ux0 = 1e30, ux1 = -1e30, vy0 = 1e30, vy1 = -1e30;
    for (const Primitive& p : model.prims) {
        const V3 h = p.kind == Primitive::Kind::Box ? p.half : V3{p.half.x, p.half.x, p.half.z};
        for (int k = 0; k < 8; ++k) {
            const V3 c{(k & 1) ? h.x : -h.x, (k & 2) ? h.y : -h.y, (k & 4) ? h.z : -h.z};
            const V3 X = pose.apply(p.center + p.rot.apply(c));
            if (X.z <= 1.0) return false;
            double u, v;
            cam.project(X, u, v);
            ux0 = std::min(ux0, u), ux1 = std::max(ux1, u), vy0 = std::min(vy0, v), vy1 = std::max(vy1, v);
        }
    }
    x0 = std::max(0, static_cast<int>(std::floor(ux0)) - 1), x1 = std::min(cam.width - 1, static_cast<int>(std::ceil(ux1)) + 1);
    y0 = std::max(0, static_cast<int>(std::floor(vy0)) - 1), y1 = std::min(cam.height - 1, static_cast<int>(std::ceil(vy1)) + 1);
    return x0 <= x1 && y0 <= y1;
}

} // namespace

int render_model_surface(const PartModel& model, const Pose& pose, const Intrinsics& cam, std::vector<ModelSurfacePoint>& out) {
    out.clear();
    int x0, x1, y0, y1;
    if (!screen_box(model, pose, cam, x0, x1, y0, y1)) return 0;
    const int w = x1 - x0 + 1, h = y1 - y0 + 1;
    std::vector<std::int32_t> index(static_cast<std::size_t>(w) * h, -1);
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            const V3 ray{(x - cam.cx) / cam.f, (y - cam.cy) / cam.f, 1.0};
            double z;
            V3 n;
            if (!raycast(model, pose, ray, z, &n)) continue;
            ModelSurfacePoint sp;
            sp.x = x, sp.y = y, sp.depth_mm = z;
            sp.normal = n;
            sp.facing = std::max(0.0, -dot(n, normalized(ray)));
            index[static_cast<std::size_t>(y - y0) * w + (x - x0)] = static_cast<std::int32_t>(out.size());
            out.push_back(sp);
        }
    auto on = [&](int x, int y) {
        return x >= x0 && y >= y0 && x <= x1 && y <= y1 && index[static_cast<std::size_t>(y - y0) * w + (x - x0)] >= 0;
    };
    for (ModelSurfacePoint& sp : out)
        sp.interior = on(sp.x - 2, sp.y) && on(sp.x + 2, sp.y) && on(sp.x, sp.y - 2) && on(sp.x, sp.y + 2) &&
                      on(sp.x - 2, sp.y - 2) && on(sp.x + 2, sp.y + 2) && on(sp.x + 2, sp.y - 2) && on(sp.x - 2, sp.y + 2);
    return static_cast<int>(out.size());
}

int render_model_edges(const PartModel& model, const Pose& pose, const Intrinsics& cam, double ring_radius_mm,
                       std::vector<ModelEdgePoint>& out) {
    out.clear();
    int x0, x1, y0, y1;
    if (!screen_box(model, pose, cam, x0, x1, y0, y1)) return 0;
    // A one-pixel margin of "off the part" around the window.
    const int w = x1 - x0 + 5, h = y1 - y0 + 5;
    const double inf = std::numeric_limits<double>::infinity();
    std::vector<double> depth(static_cast<std::size_t>(w) * h, inf);
    int area = 0;
    for (int y = y0; y <= y1; ++y)
        for (int x = x0; x <= x1; ++x) {
            double z;
            if (raycast(model, pose, V3{(x - cam.cx) / cam.f, (y - cam.cy) / cam.f, 1.0}, z))
                depth[static_cast<std::size_t>(y - y0 + 2) * w + (x - x0 + 2)] = z, ++area;
        }
    auto D = [&](int i, int j) { return depth[static_cast<std::size_t>(j) * w + i]; };
    const double fr = cam.f * ring_radius_mm;
    // q is "farther" from p when off the part or when its step casts a shadow >= 1 px.
    auto farther = [&](double zp, double zq) { return !std::isfinite(zq) || fr * (1.0 / zp - 1.0 / zq) >= 1.0; };
    for (int j = 2; j < h - 2; ++j)
        for (int i = 2; i < w - 2; ++i) {
            const double zp = D(i, j);
            if (!std::isfinite(zp)) continue;
            if (!(farther(zp, D(i - 1, j)) || farther(zp, D(i + 1, j)) || farther(zp, D(i, j - 1)) || farther(zp, D(i, j + 1))))
                continue;
            double nx = 0, ny = 0;
            for (int dj = -2; dj <= 2; ++dj)
                for (int di = -2; di <= 2; ++di) {
                    if (!di && !dj) continue;
                    if (!farther(zp, D(i + di, j + dj))) continue;
                    const double d2 = di * di + dj * dj;
                    nx += di / d2, ny += dj / d2;
                }
            const double nn = std::hypot(nx, ny);
            if (nn < 1e-9) continue;
            ModelEdgePoint e;
            e.x = x0 + i - 2;
            e.y = y0 + j - 2;
            e.nx = nx / nn, e.ny = ny / nn;
            const V3 pc{(e.x - cam.cx) / cam.f * zp, (e.y - cam.cy) / cam.f * zp, zp};
            e.local = pose.R.apply_t(pc - pose.t);
            // A camera direction parallel to the image plane at this depth whose image is the normal.
            e.local_normal = pose.R.apply_t(V3{e.nx, e.ny, 0.0});
            out.push_back(e);
        }
    return area;
}

} // namespace rfcam::pose
