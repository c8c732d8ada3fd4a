// SPDX-License-Identifier: MIT
// Procedural scenes: boxes, cylinders, spheres and planes with textures, ray cast per pixel.
//
// Scenes are built in world millimetres (z up, a table at z = 0), placed in
// front of a look-at camera, and ray cast once per pixel center: each
// primitive is tested only inside the screen rectangle of its bounding
// sphere. Every random choice comes from one Rng seeded by (name, seed), so a
// scene is a pure function of its name, seed and size.
#include "procedural.hpp"

#include "sim_math.hpp"

#include "rfcam/pose/model.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <vector>

namespace rfcam::sim {

namespace {

// ---------------------------------------------------------------- textures

/// A small RGB texture (linear), sampled with wrap-around and bilinear filtering.
struct ImageTex {
    int w = 0, h = 0;
    std::vector<float> rgb;
    [[nodiscard]] Vec3 at(int x, int y) const {
        x = ((x % w) + w) % w;
        y = ((y % h) + h) % h;
        const float* p = rgb.data() + (static_cast<std::size_t>(y) * w + x) * 3;
        return {p[0], p[1], p[2]};
    }
    [[nodiscard]] Vec3 sample(double u, double v) const {
        const double fu = std::floor(u), fv = std::floor(v);
        const int x = static_cast<int>(fu), y = static_cast<int>(fv);
        const double a = u - fu, b = v - fv;
        return (at(x, y) * (1 - a) + at(x + 1, y) * a) * (1 - b) + (at(x, y + 1) * (1 - a) + at(x + 1, y + 1) * a) * b;
    }
};

/// Value noise in [0, 1] on an integer lattice, smoothstep-interpolated.
double lattice(std::uint64_t seed, std::int64_t x, std::int64_t y) {
    const std::uint64_t h = mix64(seed ^ mix64(static_cast<std::uint64_t>(x) * 0x9E3779B97F4A7C15ull ^
                                               static_cast<std::uint64_t>(y) * 0xC2B2AE3D27D4EB4Full));
    return static_cast<double>(h >> 11) * 0x1.0p-53;
}
double value_noise(std::uint64_t seed, double u, double v) {
    const double fu = std::floor(u), fv = std::floor(v);
    const auto x = static_cast<std::int64_t>(fu), y = static_cast<std::int64_t>(fv);
    double a = u - fu, b = v - fv;
    a = a * a * (3 - 2 * a);
    b = b * b * (3 - 2 * b);
    const double top = lattice(seed, x, y) * (1 - a) + lattice(seed, x + 1, y) * a;
    const double bot = lattice(seed, x, y + 1) * (1 - a) + lattice(seed, x + 1, y + 1) * a;
    return top * (1 - b) + bot * b;
}

struct Material {
    enum class Kind { Solid, Checker, Stripes, Noise, Image } kind = Kind::Solid;
    Vec3 c0{0.6, 0.6, 0.6}, c1{0.1, 0.1, 0.1};
    double scale_mm = 20.0;
    std::uint64_t seed = 0;
    std::shared_ptr<const ImageTex> image;
    double ks = 0.0, shininess = 20.0;
    double grain = 0.04; // fine brightness variation: no real surface is a flat color
    bool mono = false;   // Noise: one value for all channels (wood, metal) instead of color noise

    /// Albedo at a local surface point; textures use the two local axes
    /// across the dominant normal axis (planar mapping per face).
    [[nodiscard]] Vec3 albedo(Vec3 p, Vec3 n) const {
        double u, v;
        const double ax = std::abs(n.x), ay = std::abs(n.y), az = std::abs(n.z);
        if (az >= ax && az >= ay) u = p.x, v = p.y;
        else if (ax >= ay) u = p.y, v = p.z;
        else u = p.x, v = p.z;
        Vec3 c = c0;
        switch (kind) {
        case Kind::Solid: break;
        case Kind::Checker:
            c = ((static_cast<std::int64_t>(std::floor(u / scale_mm)) + static_cast<std::int64_t>(std::floor(v / scale_mm))) & 1)
                    ? c1
                    : c0;
            break;
        case Kind::Stripes: c = (u / scale_mm - std::floor(u / scale_mm)) < 0.5 ? c0 : c1; break;
        case Kind::Noise: {
            Vec3 t;
            double* ch[3] = {&t.x, &t.y, &t.z};
            for (std::uint64_t k = 0; k < 3; ++k) {
                const std::uint64_t kk = mono ? 0 : k;
                *ch[k] = 0.65 * value_noise(seed + kk, u / scale_mm, v / scale_mm) +
                         0.35 * value_noise(seed + 7 + kk, 3.1 * u / scale_mm, 3.1 * v / scale_mm);
            }
            c = c0 + mul(c1 - c0, t);
            break;
        }
        case Kind::Image: c = image->sample(u / scale_mm + 0.37 * static_cast<double>(seed % 97), v / scale_mm); break;
        }
        if (grain > 0.0) c = c * (1.0 + grain * (2.0 * value_noise(seed ^ 0x6772u, u / 1.5, v / 1.5) - 1.0));
        return c;
    }
};

/// A printed poster: colored disks, rectangles, rings and bars on paper (Fig. 6-7).
std::shared_ptr<const ImageTex> make_print(Rng& rng, int size) {
    auto tex = std::make_shared<ImageTex>();
    tex->w = tex->h = size;
    tex->rgb.assign(static_cast<std::size_t>(size) * size * 3, 0.0f);
    const Vec3 paper{0.80, 0.78, 0.72};
    for (std::size_t i = 0; i < tex->rgb.size(); i += 3)
        tex->rgb[i] = static_cast<float>(paper.x), tex->rgb[i + 1] = static_cast<float>(paper.y),
        tex->rgb[i + 2] = static_cast<float>(paper.z);
    const Vec3 inks[] = {{0.70, 0.06, 0.05}, {0.05, 0.45, 0.10}, {0.04, 0.10, 0.55}, {0.75, 0.55, 0.03},
                         {0.55, 0.05, 0.40}, {0.03, 0.40, 0.50}, {0.05, 0.05, 0.05}, {0.75, 0.25, 0.05},
                         {0.30, 0.15, 0.60}, {0.40, 0.60, 0.10}};
    auto paint = [&](int x, int y, Vec3 c) {
        x = ((x % size) + size) % size, y = ((y % size) + size) % size;
        float* p = tex->rgb.data() + (static_cast<std::size_t>(y) * size + x) * 3;
        p[0] = static_cast<float>(c.x), p[1] = static_cast<float>(c.y), p[2] = static_cast<float>(c.z);
    };
    const int shapes = size / 3;
    for (int s = 0; s < shapes; ++s) {
        const Vec3 c = inks[rng.below(10)];
        const int cx = rng.below(size), cy = rng.below(size);
        const int r = 4 + rng.below(size / 10);
        const int kind = rng.below(4);
        for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) {
                const double d = std::hypot(dx, dy);
                bool in = false;
                if (kind == 0) in = d <= r;                                   // disk
                else if (kind == 1) in = std::abs(dy) <= r / 2;               // rectangle
                else if (kind == 2) in = d <= r && d >= 0.6 * r;              // ring
                else in = std::abs(dx - dy) <= 2 + r / 8 && std::abs(dx) <= r; // bar
                if (in) paint(cx + dx, cy + dy, c);
            }
    }
    // Lines of "text": small dark blocks.
    for (int line = 0; line < size / 24; ++line) {
        const int y0 = rng.below(size), x0 = rng.below(size), len = size / 4 + rng.below(size / 3);
        for (int x = 0; x < len; x += 5) {
            if (rng.chance(0.2)) continue;
            for (int dy = 0; dy < 4; ++dy)
                for (int dx = 0; dx < 4; ++dx) paint(x0 + x + dx, y0 + dy, {0.06, 0.06, 0.07});
        }
    }
    return tex;
}

// -------------------------------------------------------------- primitives

struct Prim {
    enum class Kind { Rect, Box, Sphere, Cylinder } kind = Kind::Box;
    Vec3 center;   // camera coordinates
    Mat3 rot;      // local -> camera
    Vec3 half;     // Rect: (hx, hy, -); Box: half extents; Sphere: (r, -, -); Cylinder: (r, -, half length)
    int material = 0;
};

/// Intersects the camera ray d = (X, Y, 1) with a primitive. t is the depth
/// Z of the hit (d has unit z); lp and ln are the local point and normal.
bool intersect(const Prim& pr, Vec3 d, double& t, Vec3& lp, Vec3& ln) {
    const Vec3 o = pr.rot.apply_t(-pr.center);
    const Vec3 dl = pr.rot.apply_t(d);
    constexpr double kTiny = 1e-12, kNear = 1.0;
    switch (pr.kind) {
    case Prim::Kind::Rect: {
        if (std::abs(dl.z) < kTiny) return false;
        t = -o.z / dl.z;
        if (t <= kNear) return false;
        lp = o + dl * t;
        if (std::abs(lp.x) > pr.half.x || std::abs(lp.y) > pr.half.y) return false;
        ln = {0.0, 0.0, dl.z < 0.0 ? 1.0 : -1.0};
        return true;
    }
    case Prim::Kind::Box: {
        double tmin = -std::numeric_limits<double>::infinity(), tmax = std::numeric_limits<double>::infinity();
        int axis = -1;
        const double oo[3] = {o.x, o.y, o.z}, dd[3] = {dl.x, dl.y, dl.z}, hh[3] = {pr.half.x, pr.half.y, pr.half.z};
        for (int k = 0; k < 3; ++k) {
            if (std::abs(dd[k]) < kTiny) {
                if (std::abs(oo[k]) > hh[k]) return false;
                continue;
            }
            double t1 = (-hh[k] - oo[k]) / dd[k], t2 = (hh[k] - oo[k]) / dd[k];
            if (t1 > t2) std::swap(t1, t2);
            if (t1 > tmin) tmin = t1, axis = k;
            tmax = std::min(tmax, t2);
        }
        if (axis < 0 || tmin > tmax || tmin <= kNear) return false;
        t = tmin;
        lp = o + dl * t;
        double n[3] = {0, 0, 0};
        n[axis] = dd[axis] < 0.0 ? 1.0 : -1.0;
        ln = {n[0], n[1], n[2]};
        return true;
    }
    case Prim::Kind::Sphere: {
        const double r = pr.half.x;
        const double a = dot(dl, dl), b = 2.0 * dot(o, dl), c = dot(o, o) - r * r;
        const double disc = b * b - 4 * a * c;
        if (disc < 0.0) return false;
        t = (-b - std::sqrt(disc)) / (2 * a);
        if (t <= kNear) return false;
        lp = o + dl * t;
        ln = lp * (1.0 / r);
        return true;
    }
    case Prim::Kind::Cylinder: {
        const double r = pr.half.x, hl = pr.half.z;
        double best = std::numeric_limits<double>::infinity();
        const double a = dl.x * dl.x + dl.y * dl.y;
        if (a > kTiny) {
            const double b = 2.0 * (o.x * dl.x + o.y * dl.y), c = o.x * o.x + o.y * o.y - r * r;
            const double disc = b * b - 4 * a * c;
            if (disc >= 0.0) {
                const double ts = (-b - std::sqrt(disc)) / (2 * a);
                const double z = o.z + ts * dl.z;
                if (ts > kNear && std::abs(z) <= hl) {
                    best = ts;
                    lp = o + dl * ts;
                    ln = Vec3{lp.x / r, lp.y / r, 0.0};
                }
            }
        }
        if (std::abs(dl.z) > kTiny) {
            for (double s : {-1.0, 1.0}) {
                if (dl.z * s >= 0.0) continue; // only caps facing the ray
                const double tc = (s * hl - o.z) / dl.z;
                const Vec3 q = o + dl * tc;
                if (tc > kNear && tc < best && q.x * q.x + q.y * q.y <= r * r) {
                    best = tc;
                    lp = q;
                    ln = {0.0, 0.0, s};
                }
            }
        }
        if (!std::isfinite(best)) return false;
        t = best;
        return true;
    }
    }
    return false;
}

double bounding_radius(const Prim& p) {
    switch (p.kind) {
    case Prim::Kind::Rect: return std::hypot(p.half.x, p.half.y);
    case Prim::Kind::Box: return norm(p.half);
    case Prim::Kind::Sphere: return p.half.x;
    case Prim::Kind::Cylinder: return std::hypot(p.half.x, p.half.z);
    }
    return 0.0;
}

// ----------------------------------------------------------------- builder

/// World (z up, mm) to camera, and the primitives placed in it.
class Builder {
public:
    Builder(const Camera& cam, Vec3 eye, Vec3 target) : cam_(cam), eye_(eye) {
        const Vec3 f = normalize(target - eye);
        Vec3 up{0, 0, 1};
        if (std::abs(dot(f, up)) > 0.999) up = {0, 1, 0}; // looking straight down: image up = world +y
        const Vec3 right = normalize(cross(f, up));
        const Vec3 down = cross(f, right);
        // Rows of the world->camera rotation are the camera axes in world coordinates.
        to_cam_ = Mat3{{right.x, down.x, f.x}, {right.y, down.y, f.y}, {right.z, down.z, f.z}};
        up_cam_ = to_cam_.apply({0, 0, 1});
    }

    int material(const Material& m) {
        materials_.push_back(m);
        return static_cast<int>(materials_.size()) - 1;
    }
    /// local_to_world: columns are the primitive's local axes in world coordinates.
    void add(Prim::Kind kind, Vec3 center_w, const Mat3& local_to_world, Vec3 half, int mat) {
        Prim p;
        p.kind = kind;
        p.center = to_cam_.apply(center_w - eye_);
        p.rot = local_to_world.then(to_cam_);
        p.half = half;
        p.material = mat;
        prims_.push_back(p);
    }
    void box(Vec3 c, Vec3 half, double yaw, int mat, const Mat3& tilt = {}) {
        add(Prim::Kind::Box, c, tilt.then(rot_z(yaw)), half, mat);
    }
    void sphere(Vec3 c, double r, int mat) { add(Prim::Kind::Sphere, c, {}, {r, r, r}, mat); }
    void cylinder(Vec3 c, Vec3 axis, double r, double half_len, int mat) {
        const Vec3 a = normalize(axis);
        const Vec3 ref = std::abs(a.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
        const Vec3 x = normalize(cross(ref, a));
        add(Prim::Kind::Cylinder, c, Mat3{x, cross(a, x), a}, {r, 0, half_len}, mat);
    }
    /// A rectangle with normal `n` (world), half sizes hx, hy.
    void rect(Vec3 c, Vec3 n, double hx, double hy, int mat) {
        const Vec3 z = normalize(n);
        const Vec3 ref = std::abs(z.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
        const Vec3 x = normalize(cross(ref, z));
        add(Prim::Kind::Rect, c, Mat3{x, cross(z, x), z}, {hx, hy, 0}, mat);
    }

    /// Parts (bin scenes): the primitives added between begin_part() and the
    /// next begin_part() or render() belong to one part whose origin is
    /// `center_w` and whose axes are `local_to_world`'s columns.
    void begin_part(const std::string& model, Vec3 center_w, const Mat3& local_to_world) {
        PartRec r;
        r.model = model;
        r.first = prims_.size();
        r.center = to_cam_.apply(center_w - eye_);
        r.rot = local_to_world.then(to_cam_);
        parts_.push_back(r);
    }

    /// Bin scenes: the plane (world) the parts rest on, through `point_w` with normal `normal_w` (up).
    void support(Vec3 point_w, Vec3 normal_w) {
        has_support_ = true;
        support_normal_ = normalize(to_cam_.apply(normal_w));
        support_offset_ = dot(support_normal_, to_cam_.apply(point_w - eye_));
    }

    void render(const std::string& name, Scene& out) const;

private:
    bool has_support_ = false;
    Vec3 support_normal_{0, 0, -1};
    double support_offset_ = 0.0;
    struct PartRec {
        std::string model;
        std::size_t first = 0; // its primitives: [first, next part's first or the end)
        Vec3 center;           // camera frame
        Mat3 rot;              // part -> camera
    };
    /// Fills out.parts from the id map (primitive index per pixel, -1 none).
    void part_truth(const std::vector<int>& id, Scene& out) const;
    std::vector<PartRec> parts_;
    Camera cam_;
    Vec3 eye_;
    Mat3 to_cam_;
    Vec3 up_cam_;
    std::vector<Material> materials_;
    std::vector<Prim> prims_;
};

void Builder::render(const std::string& name, Scene& out) const {
    const int w = cam_.width, h = cam_.height;
    out = Scene{};
    out.name = name;
    out.camera = cam_;
    out.ambient_up = up_cam_;
    out.has_support = has_support_;
    out.support_normal = support_normal_;
    out.support_offset_mm = support_offset_;
    std::vector<double> depth(static_cast<std::size_t>(w) * h, std::numeric_limits<double>::infinity());
    std::vector<int> id(depth.size(), -1);
    auto ray = [&](int x, int y) { return Vec3{(x - cam_.cx) / cam_.focal_px, (y - cam_.cy) / cam_.focal_px, 1.0}; };
    for (std::size_t k = 0; k < prims_.size(); ++k) {
        const Prim& p = prims_[k];
        // Screen rectangle of the bounding sphere (corners of its bounding box).
        int x0 = 0, x1 = w - 1, y0 = 0, y1 = h - 1;
        const double rb = bounding_radius(p);
        if (p.center.z - rb > 1.0 && rb < 1e5) {
            double xs[4], ys[4];
            int i = 0;
            for (double sz : {-rb, rb})
                for (double sxy : {-rb, rb}) {
                    xs[i] = cam_.cx + cam_.focal_px * (p.center.x + sxy) / (p.center.z + sz);
                    ys[i] = cam_.cy + cam_.focal_px * (p.center.y + sxy) / (p.center.z + sz);
                    ++i;
                }
            x0 = std::max(0, static_cast<int>(std::floor(*std::min_element(xs, xs + 4))) - 1);
            x1 = std::min(w - 1, static_cast<int>(std::ceil(*std::max_element(xs, xs + 4))) + 1);
            y0 = std::max(0, static_cast<int>(std::floor(*std::min_element(ys, ys + 4))) - 1);
            y1 = std::min(h - 1, static_cast<int>(std::ceil(*std::max_element(ys, ys + 4))) + 1);
        }
        for (int y = y0; y <= y1; ++y)
            for (int x = x0; x <= x1; ++x) {
                double t;
                Vec3 lp, ln;
                const std::size_t i = static_cast<std::size_t>(y) * w + x;
                if (intersect(p, ray(x, y), t, lp, ln) && t < depth[i]) depth[i] = t, id[i] = static_cast<int>(k);
            }
    }
    out.depth_mm.resize(w, h);
    for (auto& a : out.albedo) a.resize(w, h);
    for (auto& n : out.normal) n.resize(w, h);
    out.specular.resize(w, h, 0.0f);
    out.shininess.resize(w, h, 1.0f);
    bool any_gloss = false;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            const std::size_t i = static_cast<std::size_t>(y) * w + x;
            Vec3 alb{0.2, 0.2, 0.2}, nc{0, 0, -1};
            double z = 1e4; // nothing hit: a far dark background
            if (id[i] >= 0) {
                const Prim& p = prims_[static_cast<std::size_t>(id[i])];
                double t;
                Vec3 lp, ln;
                intersect(p, ray(x, y), t, lp, ln);
                z = t;
                nc = normalize(p.rot.apply(ln));
                const Material& m = materials_[static_cast<std::size_t>(p.material)];
                alb = m.albedo(lp, ln);
                if (m.ks > 0.0) {
                    out.specular.at(x, y) = static_cast<float>(m.ks);
                    out.shininess.at(x, y) = static_cast<float>(m.shininess);
                    any_gloss = true;
                }
            }
            out.depth_mm.at(x, y) = static_cast<float>(z);
            out.albedo[0].at(x, y) = static_cast<float>(std::clamp(alb.x, 0.0, 1.0));
            out.albedo[1].at(x, y) = static_cast<float>(std::clamp(alb.y, 0.0, 1.0));
            out.albedo[2].at(x, y) = static_cast<float>(std::clamp(alb.z, 0.0, 1.0));
            out.normal[0].at(x, y) = static_cast<float>(nc.x);
            out.normal[1].at(x, y) = static_cast<float>(nc.y);
            out.normal[2].at(x, y) = static_cast<float>(nc.z);
        }
    if (!any_gloss) {
        out.specular = Plane<float>{};
        out.shininess = Plane<float>{};
    }
    part_truth(id, out);
}

void Builder::part_truth(const std::vector<int>& id, Scene& out) const {
    const int w = cam_.width, h = cam_.height;
    auto ray = [&](int x, int y) { return Vec3{(x - cam_.cx) / cam_.focal_px, (y - cam_.cy) / cam_.focal_px, 1.0}; };
    for (std::size_t k = 0; k < parts_.size(); ++k) {
        const PartRec& r = parts_[k];
        const std::size_t last = k + 1 < parts_.size() ? parts_[k + 1].first : prims_.size();
        PartTruth t;
        t.model = r.model;
        t.position_mm = r.center;
        const Vec3 cols[3] = {r.rot.c0, r.rot.c1, r.rot.c2};
        for (int j = 0; j < 3; ++j) t.rotation[0 * 3 + j] = cols[j].x, t.rotation[1 * 3 + j] = cols[j].y, t.rotation[2 * 3 + j] = cols[j].z;
        for (int i : id) t.visible_px += i >= static_cast<int>(r.first) && i < static_cast<int>(last);
        // Its area alone: every pixel where one of its primitives is hit.
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t i = static_cast<std::size_t>(y) * w + x;
                bool hit = id[i] >= static_cast<int>(r.first) && id[i] < static_cast<int>(last);
                for (std::size_t q = r.first; q < last && !hit; ++q) {
                    const Prim& p = prims_[q];
                    // Cheap reject: the bounding sphere's screen circle.
                    const double rb = bounding_radius(p);
                    const double u = cam_.cx + cam_.focal_px * p.center.x / p.center.z, v = cam_.cy + cam_.focal_px * p.center.y / p.center.z;
                    const double span = cam_.focal_px * rb / std::max(1.0, p.center.z - rb) * 1.5 + 2;
                    if (std::abs(x - u) > span || std::abs(y - v) > span) continue;
                    double tt;
                    Vec3 lp, ln;
                    hit = intersect(p, ray(x, y), tt, lp, ln);
                }
                t.area_px += hit;
            }
        t.visible_fraction = t.area_px > 0 ? double(t.visible_px) / t.area_px : 0.0;
        out.parts.push_back(t);
    }
}

// ------------------------------------------------------------------ scenes

Vec3 gray(double v) { return {v, v, v}; }

/// A neutral, slightly varied object color (paper, wood, plastic, cardboard).
Vec3 neutral(Rng& rng) {
    const double v = rng.range(0.45, 0.8);
    return {v * rng.range(0.97, 1.03), v * rng.range(0.96, 1.02), v * rng.range(0.9, 1.0)};
}

Material solid(Vec3 c, double ks = 0.0, double shininess = 20.0) {
    Material m;
    m.c0 = c;
    m.ks = ks;
    m.shininess = shininess;
    return m;
}

/// Camera on a sphere around `target`: `pitch_deg` down from horizontal.
Builder look_at(const Camera& cam, Vec3 target, double dist_mm, double pitch_deg) {
    const double p = pitch_deg * kDeg;
    const Vec3 eye = target + Vec3{0.0, -std::cos(p), std::sin(p)} * dist_mm;
    return Builder(cam, eye, target);
}

/// Positions on the table without overlaps (bounding circles), from the seed.
struct Placer {
    Rng& rng;
    double x_lo, x_hi, y_lo, y_hi;
    std::vector<Vec3> placed; // x, y, radius
    bool place(double radius, double& x, double& y) {
        for (int attempt = 0; attempt < 200; ++attempt) {
            x = rng.range(x_lo + radius, x_hi - radius);
            y = rng.range(y_lo + radius, y_hi - radius);
            bool ok = true;
            for (const Vec3& q : placed)
                if (std::hypot(q.x - x, q.y - y) < q.z + radius + 8.0) ok = false;
            if (ok) {
                placed.push_back({x, y, radius});
                return true;
            }
        }
        return false;
    }
};

enum class Shape { Box, Cylinder, Lying, Sphere };

/// Puts one object of `shape` on the table at a free spot.
void put(Builder& b, Placer& pl, Rng& rng, Shape shape, int mat) {
    double x, y;
    switch (shape) {
    case Shape::Box: {
        const Vec3 half{rng.range(20, 55), rng.range(18, 45), rng.range(15, 50)};
        if (pl.place(std::hypot(half.x, half.y), x, y)) b.box({x, y, half.z}, half, rng.range(0, kPi), mat);
        break;
    }
    case Shape::Cylinder: {
        const double r = rng.range(14, 35), hl = rng.range(20, 60);
        if (pl.place(r, x, y)) b.cylinder({x, y, hl}, {0, 0, 1}, r, hl, mat);
        break;
    }
    case Shape::Lying: {
        const double r = rng.range(10, 22), hl = rng.range(35, 70), yaw = rng.range(0, kPi);
        if (pl.place(hl, x, y)) b.cylinder({x, y, r}, {std::cos(yaw), std::sin(yaw), 0}, r, hl, mat);
        break;
    }
    case Shape::Sphere: {
        const double r = rng.range(18, 42);
        if (pl.place(r, x, y)) b.sphere({x, y, r}, r, mat);
        break;
    }
    }
}

/// The top view of a table: objects from above at an angle.
Builder tabletop(const Camera& cam, Rng& rng, const Material& table) {
    // Draws in named steps: the order of a call's arguments is unspecified
    // (x86-64 and aarch64 compilers differ), so the scene would depend on it.
    const double elevation = rng.range(52, 60), distance = rng.range(600, 640);
    Builder b = look_at(cam, {0, 0, 20}, distance, elevation);
    b.rect({0, 0, 0}, {0, 0, 1}, 2000, 2000, b.material(table));
    return b;
}

/// The front view: objects on a table in front of a wall (posters, patterns).
Builder front(const Camera& cam, Rng& rng, const Material& table, const Material& wall) {
    const double elevation = rng.range(18, 24), distance = rng.range(580, 620);
    Builder b = look_at(cam, {0, 0, 60}, distance, elevation);
    b.rect({0, 0, 0}, {0, 0, 1}, 2000, 2000, b.material(table));
    b.rect({0, 130, 0}, {0, -1, 0}, 2000, 2000, b.material(wall));
    return b;
}

Material table_wood() {
    Material m;
    m.kind = Material::Kind::Noise;
    m.c0 = {0.52, 0.44, 0.34};
    m.c1 = {0.62, 0.54, 0.42};
    m.scale_mm = 35.0;
    m.seed = 11;
    m.mono = true;
    return m;
}

Material plain_wall() { return solid({0.72, 0.71, 0.68}); }

void scene_box(Builder& b, Rng& rng) {
    const Vec3 half{rng.range(45, 60), rng.range(35, 45), rng.range(35, 45)};
    const double yaw = rng.range(-0.5, 0.5);
    const double x = rng.range(-20, 20), y = rng.range(-15, 15);
    b.box({x, y, half.z}, half, yaw, b.material(solid(gray(0.7))));
}

void scene_objects(Builder& b, Rng& rng, std::initializer_list<Shape> shapes, int count,
                   const std::function<Material(Rng&)>& mat, double y_hi = 110) {
    Placer pl{rng, -190, 190, -130, y_hi, {}};
    for (int i = 0; i < count; ++i) {
        const Shape s = *(shapes.begin() + rng.below(static_cast<int>(shapes.size())));
        put(b, pl, rng, s, b.material(mat(rng)));
    }
}

/// Bin picking: a plastic bin seen from above, semi-specular parts piled in it.
/// Axis-aligned half extents of a box of half sizes `half` rotated by r.
Vec3 box_extent(const Mat3& r, Vec3 half) {
    return {std::abs(r.c0.x) * half.x + std::abs(r.c1.x) * half.y + std::abs(r.c2.x) * half.z,
            std::abs(r.c0.y) * half.x + std::abs(r.c1.y) * half.y + std::abs(r.c2.y) * half.z,
            std::abs(r.c0.z) * half.x + std::abs(r.c1.z) * half.y + std::abs(r.c2.z) * half.z};
}

/// Axis-aligned half extents of a cylinder of radius rr and half length hl along the unit axis a.
Vec3 cylinder_extent(double rr, double hl, Vec3 a) {
    return {std::abs(a.x) * hl + rr * std::sqrt(std::max(0.0, 1 - a.x * a.x)),
            std::abs(a.y) * hl + rr * std::sqrt(std::max(0.0, 1 - a.y * a.y)),
            std::abs(a.z) * hl + rr * std::sqrt(std::max(0.0, 1 - a.z * a.z))};
}

/// The height of a pile of parts in a tray of half size bx x by, on a 4 mm
/// grid starting at 4 mm (the tray's floor), for resting parts on others.
class PileHeights {
public:
    PileHeights(double bx, double by)
        : bx_(bx), by_(by), w_(static_cast<int>(2 * bx / kCell) + 1), h_(static_cast<int>(2 * by / kCell) + 1),
          height_(static_cast<std::size_t>(w_) * h_, 4.0) {}
    /// The highest point under the footprint c +- shrink * e.
    [[nodiscard]] double highest(Vec3 c, Vec3 e, double shrink) const {
        int i0, j0, i1, j1;
        cell(c.x - e.x * shrink, c.y - e.y * shrink, i0, j0);
        cell(c.x + e.x * shrink, c.y + e.y * shrink, i1, j1);
        double z = 0.0;
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) z = std::max(z, height_[static_cast<std::size_t>(j) * w_ + i]);
        return z;
    }
    /// Raises the pile under the footprint c +- shrink * e to `top`.
    void raise(Vec3 c, Vec3 e, double shrink, double top) {
        int i0, j0, i1, j1;
        cell(c.x - e.x * shrink, c.y - e.y * shrink, i0, j0);
        cell(c.x + e.x * shrink, c.y + e.y * shrink, i1, j1);
        for (int j = j0; j <= j1; ++j)
            for (int i = i0; i <= i1; ++i) {
                double& hv = height_[static_cast<std::size_t>(j) * w_ + i];
                hv = std::max(hv, top);
            }
    }

private:
    static constexpr double kCell = 4.0;
    void cell(double x, double y, int& i, int& j) const {
        i = std::clamp(static_cast<int>((x + bx_) / kCell), 0, w_ - 1);
        j = std::clamp(static_cast<int>((y + by_) / kCell), 0, h_ - 1);
    }
    double bx_, by_;
    int w_, h_;
    std::vector<double> height_;
};

void scene_bin(const Camera& cam, Rng& rng, Scene& out) {
    Builder b(cam, {rng.range(-5, 5), rng.range(-5, 5), rng.range(500, 530)}, {0, 0, 0});
    Material floor;
    floor.kind = Material::Kind::Noise;
    floor.c0 = {0.26, 0.29, 0.34};
    floor.c1 = {0.32, 0.35, 0.40};
    floor.scale_mm = 25;
    floor.mono = true;
    floor.ks = 0.05;
    floor.shininess = 8;
    const int mf = b.material(floor);
    b.rect({0, 0, -1}, {0, 0, 1}, 2000, 2000, b.material(solid({0.45, 0.44, 0.42}))); // the table under the bin
    const double bx = 165, by = 125, wall_h = 85, t = 6;
    b.box({0, 0, 2}, {bx + t, by + t, 2}, 0, mf);
    b.support({0, 0, 4}, {0, 0, 1}); // the bin's floor: the parts rest on it or on each other
    b.box({bx + t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mf);
    b.box({-bx - t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mf);
    b.box({0, by + t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mf);
    b.box({0, -by - t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mf);

    // One part type (as in bin picking): a shaft with a square flange.
    Material metal;
    metal.kind = Material::Kind::Noise;
    metal.c0 = {0.42, 0.43, 0.45};
    metal.c1 = {0.52, 0.53, 0.55};
    metal.scale_mm = 6;
    metal.seed = 5;
    metal.mono = true;
    metal.ks = 0.35;
    metal.shininess = 25;
    const int mm = b.material(metal);
    const double shaft_r = 11, shaft_hl = 34, flange_h = 19, flange_t = 4.5;
    PileHeights pile(bx, by);
    const int parts = 14 + rng.below(6);
    const double max_top = wall_h - 10.0; // the pile stays below the rim
    for (int k = 0, tries = 0; k < parts && tries < 200; ++tries) {
        // Random orientation: mostly lying, some tilted on others.
        const Mat3 r = rot_x(rng.range(-0.35, 0.35) + kPi / 2).then(rot_y(rng.range(-0.45, 0.45))).then(rot_z(rng.range(0, 2 * kPi)));
        const Vec3 axis = r.c2;
        // Component extents (axis-aligned) relative to the part's center.
        const Vec3 flange_off = axis * (shaft_hl + flange_t);
        const Vec3 flange_half{flange_h, flange_h, flange_t};
        const Vec3 fe = box_extent(r, flange_half);
        const Vec3 se = cylinder_extent(shaft_r, shaft_hl, axis);
        const double ex = std::max(se.x, std::abs(flange_off.x) + fe.x), ey = std::max(se.y, std::abs(flange_off.y) + fe.y);
        const double cx = rng.range(-bx + ex, bx - ex), cy = rng.range(-by + ey, by - ey);
        // Rest on the highest point of the pile under each component (the
        // footprints are shrunk: bounding boxes overstate round parts).
        const Vec3 c0{cx, cy, 0}, c1{cx + flange_off.x, cy + flange_off.y, 0};
        double z = std::max({0.0, pile.highest(c0, se, 0.7) + se.z, pile.highest(c1, fe, 0.7) - (flange_off.z - fe.z)});
        z -= 3.0; // settle a little into the pile (contact, no floating)
        if (z + std::max(se.z, flange_off.z + fe.z) > max_top) continue; // would stick out: try elsewhere
        ++k;
        pile.raise(c0, se, 0.6, z + se.z);
        pile.raise(c1, fe, 0.6, z + flange_off.z + fe.z);
        const Vec3 center{cx, cy, z};
        b.begin_part("flange-shaft", center, r); // rfcam/pose/model.hpp's model of this part
        b.add(Prim::Kind::Cylinder, center, r, {shaft_r, 0, shaft_hl}, mm);
        b.add(Prim::Kind::Box, center + flange_off, r, flange_half, mm);
    }
    b.render("bin", out);
}

/// A bin of parts of the three built-in models (rfcam/pose/model.hpp):
/// shafts with a flange lying on their side, L brackets and flat Ts resting
/// on their base, each tilted by what lies under it.
void scene_bin_mixed(const Camera& cam, Rng& rng, Scene& out) {
    Builder b(cam, {rng.range(-5, 5), rng.range(-5, 5), rng.range(500, 530)}, {0, 0, 0});
    Material floor;
    floor.kind = Material::Kind::Noise;
    floor.c0 = {0.26, 0.29, 0.34};
    floor.c1 = {0.32, 0.35, 0.40};
    floor.scale_mm = 25;
    floor.mono = true;
    floor.ks = 0.05;
    floor.shininess = 8;
    const int mf = b.material(floor);
    b.rect({0, 0, -1}, {0, 0, 1}, 2000, 2000, b.material(solid({0.45, 0.44, 0.42})));
    const double bx = 165, by = 125, wall_h = 85, t = 6;
    b.box({0, 0, 2}, {bx + t, by + t, 2}, 0, mf);
    b.support({0, 0, 4}, {0, 0, 1}); // the bin's floor: the parts rest on it or on each other
    b.box({bx + t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mf);
    b.box({-bx - t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mf);
    b.box({0, by + t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mf);
    b.box({0, -by - t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mf);
    auto metal = [&](Vec3 lo, Vec3 hi, std::uint64_t seed) {
        Material m;
        m.kind = Material::Kind::Noise;
        m.c0 = lo, m.c1 = hi;
        m.scale_mm = 6;
        m.seed = seed;
        m.mono = true;
        m.ks = 0.3;
        m.shininess = 25;
        return b.material(m);
    };
    const int mats[3] = {metal({0.42, 0.43, 0.45}, {0.52, 0.53, 0.55}, 5), metal({0.50, 0.47, 0.40}, {0.60, 0.57, 0.50}, 6),
                         metal({0.36, 0.38, 0.42}, {0.46, 0.48, 0.52}, 7)};
    const auto& models = pose::builtin_models();
    auto to_mat = [](const pose::M3& m) {
        return Mat3{{m.m[0][0], m.m[1][0], m.m[2][0]}, {m.m[0][1], m.m[1][1], m.m[2][1]}, {m.m[0][2], m.m[1][2], m.m[2][2]}};
    };
    PileHeights pile(bx, by);
    const int parts = 12 + rng.below(5);
    const double max_top = wall_h - 10.0;
    for (int k = 0, tries = 0; k < parts && tries < 200; ++tries) {
        const int mi = rng.below(static_cast<int>(models.size()));
        const pose::PartModel& model = models[static_cast<std::size_t>(mi)];
        const double ta = rng.range(-1, 1) * model.tilt_a_deg * kDeg, tb = rng.range(-1, 1) * model.tilt_b_deg * kDeg;
        const double yaw = rng.range(0, 2 * kPi);
        const Mat3 r = to_mat(model.rest).then(rot_x(ta)).then(rot_y(tb)).then(rot_z(yaw));
        // Each primitive's offset from the origin and axis-aligned extent.
        std::vector<Vec3> off, ext;
        double ex = 0, ey = 0;
        for (const pose::Primitive& p : model.prims) {
            const Mat3 pr = to_mat(p.rot).then(r);
            off.push_back(r.apply({p.center.x, p.center.y, p.center.z}));
            ext.push_back(p.kind == pose::Primitive::Kind::Box ? box_extent(pr, {p.half.x, p.half.y, p.half.z})
                                                                : cylinder_extent(p.half.x, p.half.z, pr.c2));
            ex = std::max(ex, std::abs(off.back().x) + ext.back().x);
            ey = std::max(ey, std::abs(off.back().y) + ext.back().y);
        }
        if (ex >= bx || ey >= by) continue;
        const double cx = rng.range(-bx + ex, bx - ex), cy = rng.range(-by + ey, by - ey);
        double z = 0.0, top = -1e9;
        for (std::size_t i = 0; i < off.size(); ++i) {
            z = std::max(z, pile.highest({cx + off[i].x, cy + off[i].y, 0}, ext[i], 0.7) - (off[i].z - ext[i].z));
            top = std::max(top, off[i].z + ext[i].z);
        }
        z -= 2.0; // settle a little into the pile
        if (z + top > max_top) continue;
        ++k;
        const Vec3 center{cx, cy, z};
        b.begin_part(model.name, center, r);
        for (std::size_t i = 0; i < off.size(); ++i) {
            const pose::Primitive& p = model.prims[i];
            pile.raise({cx + off[i].x, cy + off[i].y, 0}, ext[i], 0.6, z + off[i].z + ext[i].z);
            b.add(p.kind == pose::Primitive::Kind::Box ? Prim::Kind::Box : Prim::Kind::Cylinder, center + off[i],
                  to_mat(p.rot).then(r), {p.half.x, p.half.y, p.half.z}, mats[mi]);
        }
    }
    b.render("bin-mixed", out);
}

void scene_thin(Builder& b, Rng& rng) {
    const int mat_wire = b.material(solid({0.55, 0.55, 0.52}, 0.2, 30));
    const int mat_dark = b.material(solid({0.25, 0.24, 0.22}));
    const int mat_light = b.material(solid({0.75, 0.74, 0.70}));
    // Rods leaning against the wall or standing at angles.
    for (int i = 0; i < 6; ++i) {
        const double r = rng.range(1.2, 3.2), hl = rng.range(90, 160);
        const double lean = rng.range(-0.7, 0.7), tilt = rng.range(-0.35, 0.0);
        const Vec3 axis{std::sin(lean), std::sin(tilt), std::cos(lean)};
        const double x = rng.range(-170, 170), y = rng.range(-70, 60);
        b.cylinder({x, y, std::abs(axis.z) * hl + r}, axis, r, hl, i % 3 == 0 ? mat_dark : mat_wire);
    }
    // Sticks lying on the table.
    for (int i = 0; i < 4; ++i) {
        const double r = rng.range(1.5, 3.0), hl = rng.range(40, 90), yaw = rng.range(0, kPi);
        b.cylinder({rng.range(-150, 150), rng.range(-110, -40), r}, {std::cos(yaw), std::sin(yaw), 0}, r, hl,
                   mat_light);
    }
    // A comb hanging in front of the wall: a spine and thin teeth.
    const double cx = rng.range(-60, 60), cz = rng.range(140, 180), yc = rng.range(40, 80);
    b.box({cx, yc, cz}, {55, 3, 6}, 0, mat_dark);
    for (int k = 0; k < 12; ++k) b.box({cx - 50 + k * 9.0, yc, cz - 30}, {1.6, 2.0, 24}, 0, mat_dark);
}

// ------------------------------------------- scenes that stress the camera

/// Saturated primaries and secondaries (posters, colored plastic): the
/// largest channel is at least 8 times the smallest.
constexpr Vec3 kSaturated[] = {{0.75, 0.05, 0.05}, {0.05, 0.60, 0.08}, {0.06, 0.08, 0.70}, {0.80, 0.70, 0.05},
                               {0.70, 0.05, 0.60}, {0.05, 0.55, 0.65}, {0.80, 0.30, 0.04}};

/// A saturated poster: the square cut into large rectangles of flat
/// saturated color (no paper showing), a few large disks on top.
std::shared_ptr<const ImageTex> make_blocks(Rng& rng, int size) {
    auto tex = std::make_shared<ImageTex>();
    tex->w = tex->h = size;
    tex->rgb.assign(static_cast<std::size_t>(size) * size * 3, 0.0f);
    auto paint = [&](int x, int y, Vec3 c) {
        x = ((x % size) + size) % size, y = ((y % size) + size) % size;
        float* p = tex->rgb.data() + (static_cast<std::size_t>(y) * size + x) * 3;
        p[0] = static_cast<float>(c.x), p[1] = static_cast<float>(c.y), p[2] = static_cast<float>(c.z);
    };
    struct Block {
        int x0, y0, x1, y1;
    };
    std::vector<Block> todo{{0, 0, size, size}};
    const int lo = size / 10; // the smallest side
    int prev = -1;
    while (!todo.empty()) {
        const Block r = todo.back();
        todo.pop_back();
        const int w = r.x1 - r.x0, h = r.y1 - r.y0;
        const bool cut_x = w >= h;
        const int side = cut_x ? w : h;
        if (side < 2 * lo || (side < size / 3 && rng.chance(0.35))) {
            int k = rng.below(7);
            if (k == prev) k = (k + 1 + rng.below(6)) % 7;
            prev = k;
            for (int y = r.y0; y < r.y1; ++y)
                for (int x = r.x0; x < r.x1; ++x) paint(x, y, kSaturated[k]);
            continue;
        }
        const int cut = lo + rng.below(side - 2 * lo + 1);
        if (cut_x) {
            todo.push_back({r.x0, r.y0, r.x0 + cut, r.y1});
            todo.push_back({r.x0 + cut, r.y0, r.x1, r.y1});
        } else {
            todo.push_back({r.x0, r.y0, r.x1, r.y0 + cut});
            todo.push_back({r.x0, r.y0 + cut, r.x1, r.y1});
        }
    }
    const int disks = 3 + rng.below(3);
    for (int s = 0; s < disks; ++s) {
        const Vec3 c = kSaturated[rng.below(7)];
        const int cx = rng.below(size), cy = rng.below(size), rad = size / 14 + rng.below(size / 10);
        for (int dy = -rad; dy <= rad; ++dy)
            for (int dx = -rad; dx <= rad; ++dx)
                if (dx * dx + dy * dy <= rad * rad) paint(cx + dx, cy + dy, c);
    }
    return tex;
}

/// Neutral gray between lo and hi, slightly tinted (cardboard, paint, plastic).
Vec3 neutral_between(Rng& rng, double lo, double hi) {
    const double v = rng.range(lo, hi);
    return {v * rng.range(0.97, 1.03), v * rng.range(0.97, 1.03), v * rng.range(0.94, 1.0)};
}

/// Neutral objects on black velvet, one or two of them dark too.
void scene_dark(const Camera& cam, Rng& rng, Scene& out) {
    Material velvet;
    velvet.kind = Material::Kind::Noise;
    velvet.c0 = gray(0.02);
    velvet.c1 = gray(0.04);
    velvet.scale_mm = 30.0;
    velvet.mono = true;
    velvet.seed = rng.next();
    Builder b = tabletop(cam, rng, velvet);
    const int count = 7 + rng.below(3); // tries: a crowded table leaves some out
    const int second_dark = 2 + rng.below(count - 2); // the first object is always dark, this one half the time
    int k = 0;
    scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Lying, Shape::Sphere}, count, [&](Rng& r) {
        const int i = k++;
        if (i == 0 || (i == second_dark && r.chance(0.5))) return solid(neutral_between(r, 0.05, 0.09));
        return solid(neutral_between(r, 0.3, 0.7));
    });
    b.render("dark", out);
}

/// Black objects on a gray table and a black board standing in front of the wall.
void scene_black(const Camera& cam, Rng& rng, Scene& out) {
    Material table;
    table.kind = Material::Kind::Noise;
    table.c0 = gray(0.42);
    table.c1 = gray(0.50);
    table.scale_mm = 30.0;
    table.mono = true;
    table.seed = 23;
    Builder b = front(cam, rng, table, plain_wall());
    // The board: thin, upright, between the objects and the wall (40-60 mm in front of it).
    const Vec3 half{rng.range(60, 90), rng.range(3, 5), rng.range(55, 75)};
    const double albedo = rng.range(0.04, 0.06), yaw = rng.range(-0.15, 0.15);
    const double x = rng.range(-110, 110), y = rng.range(72, 88);
    b.box({x, y, half.z}, half, yaw, b.material(solid(gray(albedo), 0.04, 10)));
    auto black = [](Rng& r) {
        switch (r.below(3)) {
        case 0: return solid(gray(r.range(0.04, 0.07)), 0.04, 10); // black paint
        case 1: return solid(neutral_between(r, 0.05, 0.10), r.range(0.08, 0.15), r.range(20, 40)); // black plastic
        default: { // dark rubber: matte, a fine texture
            Material m;
            m.kind = Material::Kind::Noise;
            m.c0 = gray(0.03);
            m.c1 = gray(0.05);
            m.scale_mm = 4.0;
            m.mono = true;
            m.seed = r.next();
            return m;
        }
        }
    };
    scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Sphere, Shape::Lying}, 7 + rng.below(2), black, 52);
    b.render("black", out);
}

/// Objects in front of a saturated poster that covers the wall and part of the table.
void scene_poster(const Camera& cam, Rng& rng, Scene& out) {
    Material wall;
    wall.kind = Material::Kind::Image;
    wall.image = make_blocks(rng, 512);
    wall.scale_mm = 1.3;
    Material sheet = wall;
    sheet.image = make_blocks(rng, 512);
    sheet.scale_mm = 1.1;
    Builder b = front(cam, rng, table_wood(), wall);
    // The poster's twin lying on the table up to the wall (a rect's local x is world -y here).
    b.rect({0, 10, 0.3}, {0, 0, 1}, 120, 250, b.material(sheet));
    scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Sphere, Shape::Lying}, 6 + rng.below(2),
                  [](Rng& r) { return r.chance(0.5) ? solid(neutral(r)) : solid(kSaturated[r.below(7)]); }, 70);
    b.render("poster", out);
}

/// Saturated glossy plastic parts (boxes, cylinders) piled in a saturated tray, from above.
void scene_plastic(const Camera& cam, Rng& rng, Scene& out) {
    Builder b(cam, {rng.range(-5, 5), rng.range(-5, 5), rng.range(500, 530)}, {0, 0, 0});
    b.rect({0, 0, -1}, {0, 0, 1}, 2000, 2000, b.material(solid({0.45, 0.44, 0.42}))); // the table under the tray
    const Vec3 trays[] = {kSaturated[2], kSaturated[0], kSaturated[1]}; // blue, red, green
    const int mt = b.material(solid(trays[rng.below(3)], 0.05, 12));
    const double bx = 185, by = 140, wall_h = 28, t = 5;
    b.box({0, 0, 2}, {bx + t, by + t, 2}, 0, mt);
    b.box({bx + t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mt);
    b.box({-bx - t / 2, 0, wall_h / 2}, {t / 2, by + t, wall_h / 2}, 0, mt);
    b.box({0, by + t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mt);
    b.box({0, -by - t / 2, wall_h / 2}, {bx, t / 2, wall_h / 2}, 0, mt);

    const int colors[] = {0, 1, 2, 3, 6}; // red, green, blue, yellow, orange
    PileHeights pile(bx, by); // as in the bin
    const int parts = 18 + rng.below(6);
    const double max_top = 62.0;
    for (int k = 0, tries = 0; k < parts && tries < 300; ++tries) {
        const int kind = rng.below(3); // 0 box, 1 lying cylinder, 2 standing cylinder (a puck or cap)
        Mat3 r;
        Vec3 half, e;
        if (kind == 0) {
            half = {rng.range(12, 30), rng.range(8, 20), rng.range(5, 14)};
            r = rot_x(rng.range(-0.15, 0.15)).then(rot_y(rng.range(-0.15, 0.15))).then(rot_z(rng.range(0, kPi)));
            e = box_extent(r, half);
        } else {
            half = kind == 1 ? Vec3{rng.range(7, 14), 0, rng.range(18, 40)} : Vec3{rng.range(9, 17), 0, rng.range(5, 14)};
            const double tilt = rng.range(-0.18, 0.18);
            r = (kind == 1 ? rot_x(kPi / 2 + tilt) : rot_x(tilt)).then(rot_z(rng.range(0, 2 * kPi)));
            e = cylinder_extent(half.x, half.z, r.c2);
        }
        // Toward the middle (the mean of two uniforms): parts pile up there.
        const double cx = 0.5 * (rng.range(-bx + e.x, bx - e.x) + rng.range(-bx + e.x, bx - e.x));
        const double cy = 0.5 * (rng.range(-by + e.y, by - e.y) + rng.range(-by + e.y, by - e.y));
        const double shade = rng.range(0.9, 1.05);
        const Vec3 color = kSaturated[colors[rng.below(5)]] * shade;
        const double ks = rng.range(0.05, 0.15), shininess = rng.range(15, 40);
        const Vec3 c{cx, cy, 0};
        double z = pile.highest(c, e, 0.7);
        z += e.z - 1.5; // resting on the highest point under it, settled a little
        if (z + e.z > max_top) continue; // would stick out of the pile: try elsewhere
        ++k;
        pile.raise(c, e, 0.6, z + e.z);
        b.add(kind == 0 ? Prim::Kind::Box : Prim::Kind::Cylinder, {cx, cy, z}, r, half,
              b.material(solid(color, ks, shininess)));
    }
    b.render("plastic", out);
}

} // namespace

std::string make_procedural_scene(const SceneRequest& req, Scene& out) {
    const Camera cam = Camera::for_size(req.width, req.height);
    std::uint64_t name_hash = 1469598103934665603ull;
    for (char c : req.name) name_hash = (name_hash ^ static_cast<unsigned char>(c)) * 1099511628211ull;
    Rng rng(mix64(req.seed) ^ name_hash);
    const std::string& n = req.name;

    if (n == "bin") {
        scene_bin(cam, rng, out);
        return {};
    }
    if (n == "bin-mixed") {
        scene_bin_mixed(cam, rng, out);
        return {};
    }
    if (n == "card") {
        // The calibration target: a flat white card filling the view, facing
        // the camera at 500 mm. It has no depth edges.
        out = Scene{};
        out.name = n;
        out.camera = cam;
        out.depth_mm.resize(req.width, req.height, 500.0f);
        for (auto& a : out.albedo) a.resize(req.width, req.height, 0.85f);
        out.normal[0].resize(req.width, req.height, 0.0f);
        out.normal[1].resize(req.width, req.height, 0.0f);
        out.normal[2].resize(req.width, req.height, -1.0f);
        return {};
    }
    if (n == "box" || n == "boxes" || n == "cylinders" || n == "spheres" || n == "shapes" || n == "colored" ||
        n == "specular") {
        Material table = table_wood();
        if (n == "colored") table = solid({0.5, 0.5, 0.49});
        if (n == "specular") table.ks = 0.04, table.shininess = 10;
        Builder b = tabletop(cam, rng, table);
        auto plain = [](Rng& r) { return solid(neutral(r)); };
        if (n == "box") scene_box(b, rng);
        else if (n == "boxes") {
            Placer pl{rng, -190, 190, -130, 110, {}};
            // A stack: a small box on a larger one (a step inside one silhouette).
            double x, y;
            const Vec3 base{rng.range(45, 60), rng.range(40, 50), rng.range(20, 35)};
            if (pl.place(std::hypot(base.x, base.y), x, y)) {
                const double yaw = rng.range(0, kPi);
                b.box({x, y, base.z}, base, yaw, b.material(plain(rng)));
                const Vec3 top{base.x * 0.55, base.y * 0.6, rng.range(15, 30)};
                const int mat = b.material(plain(rng));
                const double twist = rng.range(-0.4, 0.4);
                b.box({x, y, 2 * base.z + top.z}, top, yaw + twist, mat);
            }
            const int count = 3 + rng.below(3);
            for (int i = 0; i < count; ++i) put(b, pl, rng, Shape::Box, b.material(plain(rng)));
        } else if (n == "cylinders") scene_objects(b, rng, {Shape::Cylinder, Shape::Lying}, 5 + rng.below(3), plain);
        else if (n == "spheres") scene_objects(b, rng, {Shape::Sphere}, 4 + rng.below(3), plain);
        else if (n == "shapes")
            scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Lying, Shape::Sphere}, 6 + rng.below(3), plain);
        else if (n == "colored") {
            const Vec3 colors[] = {{0.70, 0.06, 0.05}, {0.06, 0.55, 0.10}, {0.05, 0.10, 0.65}, {0.70, 0.60, 0.05},
                                   {0.60, 0.08, 0.50}, {0.05, 0.50, 0.55}, {0.75, 0.30, 0.05}};
            int k = rng.below(7);
            scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Sphere}, 6,
                          [&](Rng&) { return solid(colors[k++ % 7]); });
        } else {
            scene_objects(b, rng, {Shape::Sphere, Shape::Cylinder, Shape::Box, Shape::Lying}, 6, [](Rng& r) {
                return solid(neutral(r) * 0.8, r.range(0.25, 0.6), r.range(15, 80));
            });
        }
        b.render(n, out);
        return {};
    }
    if (n == "checker" || n == "noise" || n == "print" || n == "thin") {
        Material table = table_wood(), wall = plain_wall();
        std::function<Material(Rng&)> objects = [](Rng& r) { return solid(neutral(r)); };
        if (n == "checker") {
            wall.kind = table.kind = Material::Kind::Checker;
            wall.c0 = gray(0.75), wall.c1 = gray(0.06), wall.scale_mm = 22;
            table.c0 = gray(0.7), table.c1 = gray(0.1), table.scale_mm = 30;
            objects = [](Rng& r) {
                Material m = solid(neutral(r));
                if (r.chance(0.4)) m.kind = Material::Kind::Checker, m.c1 = gray(0.1), m.scale_mm = r.range(8, 16);
                return m;
            };
        } else if (n == "noise") {
            wall.kind = table.kind = Material::Kind::Noise;
            wall.c0 = {0.1, 0.1, 0.1}, wall.c1 = {0.8, 0.8, 0.8}, wall.scale_mm = 18, wall.seed = rng.next();
            table.c0 = {0.15, 0.12, 0.1}, table.c1 = {0.75, 0.7, 0.65}, table.scale_mm = 28, table.seed = rng.next();
            objects = [](Rng& r) {
                Material m;
                m.kind = Material::Kind::Noise;
                m.c0 = gray(0.15), m.c1 = gray(0.85), m.scale_mm = r.range(6, 20), m.seed = r.next();
                return m;
            };
        } else if (n == "print") {
            wall.kind = table.kind = Material::Kind::Image;
            wall.image = make_print(rng, 512), wall.scale_mm = 0.8;
            table.image = make_print(rng, 512), table.scale_mm = 0.9;
            auto poster = make_print(rng, 256);
            objects = [poster](Rng& r) {
                Material m = solid(neutral(r));
                if (r.chance(0.5)) m.kind = Material::Kind::Image, m.image = poster, m.scale_mm = 0.5, m.seed = r.next();
                return m;
            };
        }
        Builder b = front(cam, rng, table, wall);
        if (n == "thin") scene_thin(b, rng);
        else scene_objects(b, rng, {Shape::Box, Shape::Cylinder, Shape::Sphere, Shape::Lying}, 5 + rng.below(2), objects, 70);
        b.render(n, out);
        return {};
    }
    if (n == "dark" || n == "black" || n == "poster" || n == "plastic") {
        if (n == "dark") scene_dark(cam, rng, out);
        else if (n == "black") scene_black(cam, rng, out);
        else if (n == "poster") scene_poster(cam, rng, out);
        else scene_plastic(cam, rng, out);
        return {};
    }
    return "unknown procedural scene '" + n + "'";
}

} // namespace rfcam::sim
