// SPDX-License-Identifier: MIT
// Row kernels of the fast extractor, written once over the vector layer in
// simd.hpp and instantiated per instruction set (one translation unit each,
// internal linkage). Each kernel does exactly the reference's IEEE
// operations in the reference's order, lane by lane.
#pragma once

#include "fast_types.hpp"
#include "rfcam/pipeline/hsv.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cstdint>

namespace rfcam::fast {
namespace {

/// Hexagon chroma (raw, for the hue tests) and confidence of one row.
template <class V>
void hs_row(const std::uint8_t* rgb1, bool bgr1, const std::uint8_t* rgb2, bool bgr2, int w, bool two,
            bool normalize, float dark_floor, float* x1, float* y1, float* x2, float* y2, float* conf) {
    // hexagon_chroma(), hexagon_distance() and hexagon_saturation(), lane by lane.
    auto chroma_of = [&]<class T>(T, typename T::F r, typename T::F g, typename T::F b, typename T::F& ca,
                                  typename T::F& cb, typename T::F& v) {
        ca = T::sub(r, T::mul(T::add(g, b), T::set(0.5f)));
        cb = T::mul(T::set(0.8660254f), T::sub(g, b));
        v = T::max(T::max(r, T::max(g, b)), T::set(dark_floor));
    };
    auto block = [&]<class T>(T tag, int i) {
        typename T::F r1, g1, b1;
        T::load_rgb(rgb1 + 3 * i, bgr1, r1, g1, b1);
        typename T::F a1, c1, v1;
        if (!two) {
            chroma_of(tag, r1, g1, b1, a1, c1, v1);
            T::store(x1 + i, a1), T::store(y1 + i, c1);
            T::store(conf + i, T::div(T::sqrt(T::add(T::mul(a1, a1), T::mul(c1, c1))), v1));
            return;
        }
        typename T::F r2, g2, b2;
        T::load_rgb(rgb2 + 3 * i, bgr2, r2, g2, b2);
        if (normalize) {
            // HsvPlanes::compute_normalized(): n = a * (255 / max(a + b, floor)).
            auto norm = [&](typename T::F& p, typename T::F& q) {
                const auto inv = T::div(T::set(255.0f), T::max(T::add(p, q), T::set(HsvPlanes::kNormalizeFloor)));
                p = T::mul(p, inv);
                q = T::mul(q, inv);
            };
            norm(r1, r2), norm(g1, g2), norm(b1, b2);
        }
        chroma_of(tag, r1, g1, b1, a1, c1, v1);
        T::store(x1 + i, a1), T::store(y1 + i, c1);
        typename T::F a2, c2, v2;
        chroma_of(tag, r2, g2, b2, a2, c2, v2);
        T::store(x2 + i, a2), T::store(y2 + i, c2);
        const auto inv = T::div(T::set(1.0f), T::mul(v1, v2));
        const auto ex = T::sub(T::mul(a1, v2), T::mul(a2, v1));
        const auto ey = T::sub(T::mul(c1, v2), T::mul(c2, v1));
        T::store(conf + i, T::mul(T::sqrt(T::add(T::mul(ex, ex), T::mul(ey, ey))), inv));
    };
    int i = 0;
    for (; i + V::kLanes <= w; i += V::kLanes) block(V{}, i);
    for (; i < w; ++i) block(simd::Scalar{}, i);
}

/// 3x3 Sobel of one row (divided by 4), border replicated, and M = gx^2 + gy^2.
template <class V>
void sobel_row(const float* up, const float* mid, const float* dn, int w, float* gx, float* gy, float* mag) {
    auto at = [&](const float* r, int x) { return r[x < 0 ? 0 : (x >= w ? w - 1 : x)]; };
    auto one = [&](int x) {
        const float a = at(up, x - 1), b = at(up, x), c = at(up, x + 1);
        const float d = at(mid, x - 1), f = at(mid, x + 1);
        const float g = at(dn, x - 1), hh = at(dn, x), i = at(dn, x + 1);
        gx[x] = ((c + 2.0f * f + i) - (a + 2.0f * d + g)) * 0.25f;
        gy[x] = ((g + 2.0f * hh + i) - (a + 2.0f * b + c)) * 0.25f;
        mag[x] = gx[x] * gx[x] + gy[x] * gy[x];
    };
    one(0);
    int x = 1;
    const auto two = V::set(2.0f), quarter = V::set(0.25f);
    for (; x + V::kLanes <= w - 1; x += V::kLanes) {
        const auto a = V::load(up + x - 1), b = V::load(up + x), c = V::load(up + x + 1);
        const auto d = V::load(mid + x - 1), f = V::load(mid + x + 1);
        const auto g = V::load(dn + x - 1), hh = V::load(dn + x), i = V::load(dn + x + 1);
        const auto ex = V::mul(V::sub(V::add(V::add(c, V::mul(two, f)), i), V::add(V::add(a, V::mul(two, d)), g)), quarter);
        const auto ey = V::mul(V::sub(V::add(V::add(g, V::mul(two, hh)), i), V::add(V::add(a, V::mul(two, b)), c)), quarter);
        V::store(gx + x, ex);
        V::store(gy + x, ey);
        V::store(mag + x, V::add(V::mul(ex, ex), V::mul(ey, ey)));
    }
    for (; x < w; ++x) one(x);
}

/// Steps 4-6 for one output row: per direction the projected Sobel, NMS
/// along it and the color check, keeping the strongest passing direction
/// (the first in ties). Writes candidates into the row's label and strength
/// and appends their indices.
template <class V>
void direction_row(const Config& cfg, const RowSet& rs, int y, int w, std::uint8_t* labels, float* strength,
                   Candidates& out) {
    const int K = rs.k_half;
    auto block = [&]<class T>(T, int x, bool check_cols) {
        using F = typename T::F;
        const F gxc = T::load(rs.gx[1] + x), gyc = T::load(rs.gy[1] + x);
        const auto gate = T::ge(T::load(rs.mag[1] + x), T::set(cfg.gate2));
        if (!T::any(gate)) return;
        // gradient_nms(), lane by lane: the neighbour pair across the edge
        // is chosen per lane by the octant of the gradient. Magnitudes come
        // from the row kernel's M = gx^2 + gy^2 plane.
        auto across = gate;
        if (cfg.thin) {
            auto mag = [&](int dx, int dy) { return T::load(rs.mag[1 + dy] + x + dx); };
            const F c = mag(0, 0);
            const F ax = T::abs(gxc), ay = T::abs(gyc), tan22 = T::set(0.41421356f);
            const auto horiz = T::ge(T::mul(ax, tan22), ay);
            const auto vert = T::land(T::lnot(horiz), T::ge(T::mul(ay, tan22), ax));
            const auto px = T::gt(gxc, T::set(0.0f)), py = T::gt(gyc, T::set(0.0f));
            const F e = mag(1, 0), w_ = mag(-1, 0), s_ = mag(0, 1), n_ = mag(0, -1);
            const F se = mag(1, 1), ne = mag(1, -1), sw = mag(-1, 1), nw = mag(-1, -1);
            // Diagonal neighbour toward (sign gx, sign gy) and its opposite.
            const F diag_fwd = T::select(px, T::select(py, se, ne), T::select(py, sw, nw));
            const F diag_back = T::select(px, T::select(py, nw, sw), T::select(py, ne, se));
            const F fwd = T::select(horiz, T::select(px, e, w_), T::select(vert, T::select(py, s_, n_), diag_fwd));
            const F back = T::select(horiz, T::select(px, w_, e), T::select(vert, T::select(py, n_, s_), diag_back));
            across = T::land(across, T::land(T::land(T::gt(c, T::set(0.0f)), T::ge(c, fwd)), T::gt(c, back)));
            if (!T::any(across)) return;
        }
        F best = T::set(0.0f), lab = T::set(0.0f);
        // Directions some lane could take (projection >= low), as bits; the
        // loop below visits only those, in order, without further branches.
        const int nd = static_cast<int>(cfg.dirs.size());
        std::uint64_t viable = nd > 64 ? ~0ull : 0;
        if (nd <= 64)
            for (int i = 0; i < nd; ++i) {
                const DirSpec& d = cfg.dirs[static_cast<std::size_t>(i)];
                const F m = T::add(T::mul(T::set(d.nx), gxc), T::mul(T::set(d.ny), gyc));
                viable |= static_cast<std::uint64_t>(T::any(T::land(T::ge(m, T::set(cfg.low)), across))) << i;
            }
        for (int di = 0; di < nd; ++di) {
            if (nd <= 64) {
                if (!viable) break;
                di = __builtin_ctzll(viable);
                viable &= viable - 1;
            }
            const DirSpec& d = cfg.dirs[static_cast<std::size_t>(di)];
            const F nx = T::set(d.nx), ny = T::set(d.ny);
            const F m = T::add(T::mul(nx, gxc), T::mul(ny, gyc));
            auto cand = T::land(T::land(T::land(T::gt(m, T::set(0.0f)), T::ge(m, T::set(cfg.low))), T::gt(m, best)),
                                across);
            auto proj = [&](int dx, int dy) {
                return T::add(T::mul(nx, T::load(rs.gx[1 + dy] + x + dx)), T::mul(ny, T::load(rs.gy[1 + dy] + x + dx)));
            };
            // The reference's bilinear sample; a zero weight adds exactly
            // nothing there, so its far row or column is not read here.
            auto sample = [&](int x0, int y0, float fx, float fy) {
                auto lerp_row = [&](int yy) {
                    const F a = proj(x0, yy);
                    if (fx == 0.0f) return a;
                    return T::add(a, T::mul(T::set(fx), T::sub(proj(x0 + 1, yy), a)));
                };
                const F top = lerp_row(y0);
                if (fy == 0.0f) return top;
                return T::add(top, T::mul(T::set(fy), T::sub(lerp_row(y0 + 1), top)));
            };
            cand = T::land(cand, T::ge(m, sample(d.s_x0, d.s_y0, d.s_fx, d.s_fy)));
            cand = T::land(cand, T::gt(m, sample(d.o_x0, d.o_y0, d.o_fx, d.o_fy)));
            const F hx = T::set(d.hx), hy = T::set(d.hy), nhx = T::set(-d.hx), nhy = T::set(-d.hy);
            const F zero = T::set(0.0f), c2 = T::set(cfg.cos_tol * cfg.cos_tol);
            // hexagon_hue_within(), lane by lane.
            auto hue_within = [&](F px, F py, F ex, F ey) {
                const F dot = T::add(T::mul(px, ex), T::mul(py, ey));
                const F bound = T::mul(c2, T::add(T::mul(px, px), T::mul(py, py)));
                const F dd = T::mul(dot, dot);
                if (cfg.cos_tol >= 0.0f) return T::land(T::gt(dot, zero), T::gt(dd, bound));
                return T::lor(T::gt(dot, zero), T::gt(bound, dd));
            };
            for (int i = 0; i < cfg.k; ++i) {
                const int dy = d.q_dy[i], dx = d.q_dx[i];
                const float* row_x1 = rs.x1[K + dy];
                if (!row_x1 || (check_cols && (x + dx < 0 || x + dx >= w))) {
                    cand = T::none_mask();
                    break;
                }
                const int q = x + dx;
                cand = T::land(cand, hue_within(T::load(row_x1 + q), T::load(rs.y1[K + dy] + q), hx, hy));
                if (cfg.two_shot)
                    cand = T::land(cand, hue_within(T::load(rs.x2[K + dy] + q), T::load(rs.y2[K + dy] + q), nhx, nhy));
                else
                    cand = T::land(cand, T::gt(T::load(rs.conf[K + dy] + q), T::set(cfg.min_saturation)));
            }
            best = T::select(cand, m, best);
            lab = T::select(cand, T::set(d.label), lab);
        }
        if (!T::any(T::gt(best, T::set(0.0f)))) return;
        float sb[8], lb[8];
        T::store_lanes(sb, best);
        T::store_lanes(lb, lab);
        for (int l = 0; l < T::kLanes; ++l) {
            if (sb[l] <= 0.0f) continue;
            strength[x + l] = sb[l];
            labels[x + l] = static_cast<std::uint8_t>(lb[l]);
            out.index.push_back(y * w + x + l);
        }
    };
    // Vector blocks only where every color-check column is inside the image.
    const int xa = std::max(1, -cfg.min_dx), xb = std::min(w - 1, w - cfg.max_dx);
    int x = 1;
    for (; x < xa && x < w - 1; ++x) block(simd::Scalar{}, x, true);
    for (; x + V::kLanes <= xb; x += V::kLanes) block(V{}, x, false);
    for (; x < w - 1; ++x) block(simd::Scalar{}, x, true);
}

} // namespace
} // namespace rfcam::fast
