// SPDX-License-Identifier: MIT
// Line fitting of edge maps and the directional chamfer distance with integral images.
#include "rfcam/pose/chamfer.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace rfcam::pose {

namespace {

constexpr double kPiD = 3.14159265358979323846;

struct Pt {
    int x, y;
};

/// Total least squares line through pts[i0..i1]; end points projected on it.
Segment fit_line(const std::vector<Pt>& pts, std::size_t i0, std::size_t i1) {
    double mx = 0, my = 0;
    const double n = static_cast<double>(i1 - i0 + 1);
    for (std::size_t i = i0; i <= i1; ++i) mx += pts[i].x, my += pts[i].y;
    mx /= n, my /= n;
    double sxx = 0, syy = 0, sxy = 0;
    for (std::size_t i = i0; i <= i1; ++i) {
        const double dx = pts[i].x - mx, dy = pts[i].y - my;
        sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
    }
    const double th = 0.5 * std::atan2(2 * sxy, sxx - syy);
    const double tx = std::cos(th), ty = std::sin(th);
    auto proj = [&](const Pt& p, double& x, double& y) {
        const double s = (p.x - mx) * tx + (p.y - my) * ty;
        x = mx + s * tx, y = my + s * ty;
    };
    Segment s;
    proj(pts[i0], s.x0, s.y0);
    proj(pts[i1], s.x1, s.y1);
    return s;
}

void split(const std::vector<Pt>& pts, std::size_t i0, std::size_t i1, const LineFitParams& p, std::vector<std::pair<std::size_t, std::size_t>>& out) {
    if (i1 < i0 + 1) return;
    const double ax = pts[i0].x, ay = pts[i0].y, bx = pts[i1].x, by = pts[i1].y;
    const double len = std::hypot(bx - ax, by - ay);
    double worst = 0;
    std::size_t at = i0;
    for (std::size_t i = i0 + 1; i < i1; ++i) {
        const double d = len > 0 ? std::abs((bx - ax) * (ay - pts[i].y) - (ax - pts[i].x) * (by - ay)) / len
                                 : std::hypot(pts[i].x - ax, pts[i].y - ay);
        if (d > worst) worst = d, at = i;
    }
    if (worst > p.max_deviation_px && at > i0 && at < i1) {
        split(pts, i0, at, p, out);
        split(pts, at, i1, p, out);
        return;
    }
    if (static_cast<int>(i1 - i0 + 1) >= p.min_pixels) out.emplace_back(i0, i1);
}

double wrap360(double a) {
    a = std::fmod(a, 360.0);
    return a < 0 ? a + 360.0 : a;
}

/// One-dimensional squared Euclidean distance transform (lower envelope of parabolas).
void edt_1d(const float* f, int n, std::ptrdiff_t step, float* d, std::vector<int>& v, std::vector<float>& z, std::vector<float>& tmp) {
    constexpr float kInf = std::numeric_limits<float>::infinity();
    tmp.resize(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) tmp[static_cast<std::size_t>(i)] = f[i * step];
    v.resize(static_cast<std::size_t>(n));
    z.resize(static_cast<std::size_t>(n) + 1);
    int k = -1;
    for (int q = 0; q < n; ++q) {
        if (!std::isfinite(tmp[static_cast<std::size_t>(q)])) continue;
        float s = -kInf;
        while (k >= 0) {
            const int r = v[static_cast<std::size_t>(k)];
            s = ((tmp[static_cast<std::size_t>(q)] + float(q) * float(q)) - (tmp[static_cast<std::size_t>(r)] + float(r) * float(r))) / (2.0f * float(q - r));
            if (s <= z[static_cast<std::size_t>(k)]) --k;
            else break;
        }
        ++k;
        v[static_cast<std::size_t>(k)] = q;
        z[static_cast<std::size_t>(k)] = k == 0 ? -kInf : s;
        z[static_cast<std::size_t>(k) + 1] = kInf;
    }
    if (k < 0) {
        for (int i = 0; i < n; ++i) d[i * step] = kInf;
        return;
    }
    int j = 0;
    for (int q = 0; q < n; ++q) {
        while (z[static_cast<std::size_t>(j) + 1] < float(q)) ++j;
        const int r = v[static_cast<std::size_t>(j)];
        d[q * step] = float(q - r) * float(q - r) + tmp[static_cast<std::size_t>(r)];
    }
}

} // namespace

std::vector<Segment> fit_segments(ConstByteView labels, const Rig& rig, const LineFitParams& params) {
    std::vector<Segment> out;
    const int w = labels.width, h = labels.height;
    if (labels.empty()) return out;
    std::vector<std::uint8_t> seen(static_cast<std::size_t>(w) * h, 0);
    auto is_edge = [&](int x, int y) { return x >= 0 && y >= 0 && x < w && y < h && labels.at(x, y) != 0 && !seen[static_cast<std::size_t>(y) * w + x]; };
    static constexpr int kNx[8] = {1, 0, -1, 0, 1, -1, -1, 1}, kNy[8] = {0, 1, 0, -1, 1, 1, -1, -1}; // 4-neighbours first
    std::vector<Pt> fwd, bwd, chain;
    std::vector<std::pair<std::size_t, std::size_t>> pieces;
    const int n_led = rig.size();
    for (int sy = 0; sy < h; ++sy)
        for (int sx = 0; sx < w; ++sx) {
            if (!is_edge(sx, sy)) continue;
            seen[static_cast<std::size_t>(sy) * w + sx] = 1;
            auto walk = [&](std::vector<Pt>& path) {
                path.clear();
                Pt p{sx, sy};
                for (;;) {
                    bool moved = false;
                    for (int k = 0; k < 8; ++k) {
                        const int x = p.x + kNx[k], y = p.y + kNy[k];
                        if (is_edge(x, y)) {
                            seen[static_cast<std::size_t>(y) * w + x] = 1;
                            p = {x, y};
                            path.push_back(p);
                            moved = true;
                            break;
                        }
                    }
                    if (!moved) break;
                }
            };
            walk(fwd);
            walk(bwd);
            chain.assign(bwd.rbegin(), bwd.rend());
            chain.push_back({sx, sy});
            chain.insert(chain.end(), fwd.begin(), fwd.end());
            if (static_cast<int>(chain.size()) < params.min_pixels) continue;
            pieces.clear();
            split(chain, 0, chain.size() - 1, params, pieces);
            for (auto [i0, i1] : pieces) {
                Segment s = fit_line(chain, i0, i1);
                const double tx = s.x1 - s.x0, ty = s.y1 - s.y0;
                double ux = 0, uy = 0;
                int led = 0;
                for (std::size_t i = i0; i <= i1; ++i) {
                    const int l = labels.at(chain[i].x, chain[i].y);
                    if (l >= 1 && l <= n_led) {
                        const Vec2 u = direction_of(rig.leds[static_cast<std::size_t>(l - 1)].angle_deg);
                        ux += u.x, uy += u.y, ++led;
                    }
                }
                double nx = -ty, ny = tx; // a perpendicular
                s.directed = 2 * led > static_cast<int>(i1 - i0 + 1) && std::abs(nx * ux + ny * uy) > 1e-9;
                if (s.directed && nx * ux + ny * uy < 0) nx = -nx, ny = -ny;
                double a = wrap360(std::atan2(ny, nx) * 180.0 / kPiD);
                if (!s.directed && a >= 180.0) a -= 180.0;
                s.normal_deg = a;
                out.push_back(s);
            }
        }
    return out;
}

int DirectionalChamfer::channel_of(double normal_deg) const {
    const double span = p_.directed ? 360.0 : 180.0;
    double a = std::fmod(normal_deg, span);
    if (a < 0) a += span;
    return static_cast<int>(std::lround(a / (span / q_))) % q_;
}

int DirectionalChamfer::offset(const LineGeom& g, int a) const { return static_cast<int>(std::lround(a * g.slope)); }

void DirectionalChamfer::build(const std::vector<Segment>& segments, int width, int height, const ChamferParams& params) {
    p_ = params;
    w_ = width, h_ = height;
    q_ = std::max(2, params.channels);
    const double span = p_.directed ? 360.0 : 180.0;
    geom_.assign(static_cast<std::size_t>(q_), {});
    for (int c = 0; c < q_; ++c) {
        const double t = (c * span / q_ + 90.0) * kPiD / 180.0; // the line direction: normal + 90
        const double dx = std::cos(t), dy = std::sin(t);
        LineGeom& g = geom_[static_cast<std::size_t>(c)];
        g.x_major = std::abs(dx) >= std::abs(dy);
        g.slope = g.x_major ? dy / dx : dx / dy;
    }
    const std::size_t n = static_cast<std::size_t>(w_) * h_;
    constexpr float kInf = std::numeric_limits<float>::infinity();
    dt_.resize(static_cast<std::size_t>(q_));
    for (auto& d : dt_) d.assign(n, kInf);
    // Edge pixels of every segment in its channel(s).
    for (const Segment& s : segments) {
        std::vector<int> chans{channel_of(s.normal_deg)};
        if (p_.directed && !s.directed) chans.push_back(channel_of(s.normal_deg + 180.0));
        const double len = s.length();
        const int steps = std::max(1, static_cast<int>(std::ceil(len * 2)));
        for (int k = 0; k <= steps; ++k) {
            const double f = double(k) / steps;
            const int x = static_cast<int>(std::lround(s.x0 + f * (s.x1 - s.x0))), y = static_cast<int>(std::lround(s.y0 + f * (s.y1 - s.y0)));
            if (x < 0 || y < 0 || x >= w_ || y >= h_) continue;
            for (int c : chans) dt_[static_cast<std::size_t>(c)][static_cast<std::size_t>(y) * w_ + x] = 0.0f;
        }
    }
    // Euclidean distance per channel, truncated at tau.
    std::vector<int> v;
    std::vector<float> z, tmp, col(n);
    const float tau = static_cast<float>(p_.tau_px);
    for (auto& d : dt_) {
        for (int y = 0; y < h_; ++y) edt_1d(d.data() + static_cast<std::size_t>(y) * w_, w_, 1, col.data() + static_cast<std::size_t>(y) * w_, v, z, tmp);
        for (int x = 0; x < w_; ++x) edt_1d(col.data() + x, h_, w_, d.data() + x, v, z, tmp);
        for (float& e : d) e = std::min(tau, std::sqrt(e));
    }
    // The orientation term: neighbouring channels cost lambda * (span / q) in radians each, circularly.
    const float step = static_cast<float>(p_.lambda_px_per_rad * (span / q_) * kPiD / 180.0);
    for (int pass = 0; pass < 2; ++pass)
        for (int k = 1; k < 2 * q_; ++k) {
            const int c = k % q_, b = (k - 1) % q_;
            const int cc = pass == 0 ? c : q_ - 1 - c, bb = pass == 0 ? b : q_ - 1 - b;
            float* dc = dt_[static_cast<std::size_t>(cc)].data();
            const float* db = dt_[static_cast<std::size_t>(bb)].data();
            for (std::size_t i = 0; i < n; ++i) dc[i] = std::min(dc[i], db[i] + step);
        }
    // Integral images along each channel's digital lines, in place.
    for (int c = 0; c < q_; ++c) {
        const LineGeom& g = geom_[static_cast<std::size_t>(c)];
        float* d = dt_[static_cast<std::size_t>(c)].data();
        if (g.x_major) {
            for (int x = 1; x < w_; ++x) {
                const int dy = offset(g, x) - offset(g, x - 1);
                for (int y = 0; y < h_; ++y) {
                    const int py = y - dy;
                    if (py >= 0 && py < h_) d[static_cast<std::size_t>(y) * w_ + x] += d[static_cast<std::size_t>(py) * w_ + x - 1];
                }
            }
        } else {
            for (int y = 1; y < h_; ++y) {
                const int dx = offset(g, y) - offset(g, y - 1);
                float* row = d + static_cast<std::size_t>(y) * w_;
                const float* prev = d + static_cast<std::size_t>(y - 1) * w_;
                for (int x = 0; x < w_; ++x) {
                    const int px = x - dx;
                    if (px >= 0 && px < w_) row[x] += prev[px];
                }
            }
        }
    }
    integral_.swap(dt_);
    dt_.clear();
}

float DirectionalChamfer::dt(int c, int x, int y) const {
    const LineGeom& g = geom_[static_cast<std::size_t>(c)];
    const float* I = integral_[static_cast<std::size_t>(c)].data();
    const float here = I[static_cast<std::size_t>(y) * w_ + x];
    if (g.x_major) {
        if (x == 0) return here;
        const int py = y - (offset(g, x) - offset(g, x - 1));
        return py >= 0 && py < h_ ? here - I[static_cast<std::size_t>(py) * w_ + x - 1] : here;
    }
    if (y == 0) return here;
    const int px = x - (offset(g, y) - offset(g, y - 1));
    return px >= 0 && px < w_ ? here - I[static_cast<std::size_t>(y - 1) * w_ + px] : here;
}

double DirectionalChamfer::dt_at(int c, double x, double y) const {
    if (!(x >= 0 && y >= 0 && x <= w_ - 1 && y <= h_ - 1)) return p_.tau_px;
    const int x0 = std::min(w_ - 2, static_cast<int>(x)), y0 = std::min(h_ - 2, static_cast<int>(y));
    const double a = x - x0, b = y - y0;
    return (dt(c, x0, y0) * (1 - a) + dt(c, x0 + 1, y0) * a) * (1 - b) + (dt(c, x0, y0 + 1) * (1 - a) + dt(c, x0 + 1, y0 + 1) * a) * b;
}

bool DirectionalChamfer::line_sum(int c, double x0, double y0, double x1, double y1, double& sum, int& samples) const {
    const LineGeom& g = geom_[static_cast<std::size_t>(c)];
    const float* I = integral_[static_cast<std::size_t>(c)].data();
    // Along the major axis a, the minor coordinate on the line through the start is k + r(a).
    const int a0 = static_cast<int>(std::lround(g.x_major ? x0 : y0)), b0 = static_cast<int>(std::lround(g.x_major ? y0 : x0));
    const int a1 = static_cast<int>(std::lround(g.x_major ? x1 : y1));
    const int lo = std::min(a0, a1), hi = std::max(a0, a1);
    const int k = b0 - offset(g, a0);
    const int na = g.x_major ? w_ : h_, nb = g.x_major ? h_ : w_;
    const int blo = k + offset(g, lo), bhi = k + offset(g, hi);
    if (lo < 0 || hi >= na || blo < 0 || blo >= nb || bhi < 0 || bhi >= nb) return false;
    auto at = [&](int a, int b) { return g.x_major ? I[static_cast<std::size_t>(b) * w_ + a] : I[static_cast<std::size_t>(a) * w_ + b]; };
    double s = at(hi, bhi);
    if (lo > 0) {
        const int bp = k + offset(g, lo - 1);
        if (bp >= 0 && bp < nb) s -= at(lo - 1, bp);
    }
    sum = s;
    samples = hi - lo + 1;
    return true;
}

bool DirectionalChamfer::line_sum_direct(int c, double x0, double y0, double x1, double y1, double& sum, int& samples) const {
    const LineGeom& g = geom_[static_cast<std::size_t>(c)];
    const int a0 = static_cast<int>(std::lround(g.x_major ? x0 : y0)), b0 = static_cast<int>(std::lround(g.x_major ? y0 : x0));
    const int a1 = static_cast<int>(std::lround(g.x_major ? x1 : y1));
    const int k = b0 - offset(g, a0);
    double s = 0;
    int n = 0;
    for (int a = std::min(a0, a1); a <= std::max(a0, a1); ++a) {
        const int b = k + offset(g, a);
        const int x = g.x_major ? a : b, y = g.x_major ? b : a;
        if (x < 0 || y < 0 || x >= w_ || y >= h_) return false;
        s += dt(c, x, y);
        ++n;
    }
    sum = s;
    samples = n;
    return true;
}

} // namespace rfcam::pose
