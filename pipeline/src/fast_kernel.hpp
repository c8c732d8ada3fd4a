// SPDX-License-Identifier: MIT
// Row kernels of the fast extractor, written once over the vector layer in
// simd.hpp and instantiated per instruction set (one translation unit each,
// internal linkage). Every value a kernel stores or compares is the
// reference's, rounded the same way, lane by lane; where a kernel takes a
// shorter route to a decision (a sign test without the sum, the threshold
// after the choice of direction), the comment there says why the decision
// is the same.
#pragma once

#include "fast_types.hpp"
#include "rfcam/pipeline/hsv.hpp"
#include "simd.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>

namespace rfcam::fast {
namespace {

/// Hexagon chroma (raw, for the hue tests) and confidence of one row.
template <class V>
void hs_row(const Config& cfg, const std::uint8_t* rgb1, bool bgr1, const std::uint8_t* rgb2, bool bgr2, int w,
            float* x1, float* y1, float* x2, float* y2, float* conf) {
    const bool two = cfg.two_shot, normalize = cfg.normalize;
    const float dark_floor = cfg.dark_floor;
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
    // Pure per-pixel work: the row's tail is one more vector overlapping
    // the last, recomputing the same values. Method::TwoShot's first step is
    // a loop of its own.
    if (two && cfg.noise_aware) {
        const NoiseAware& k = cfg.na;
        // light_chroma(), lane by lane, into x1 (a), y1 (b) and the channels' variances x2, y2, conf.
        auto light = [&]<class T>(T, int i, const typename T::F m1[3], const typename T::F m2[3]) __attribute__((always_inline)) {
            using F = typename T::F;
            F s[3], d[3], var[3], den[3];
            typename T::M clip[3];
            for (int c = 0; c < 3; ++c) {
                s[c] = T::add(m1[c], m2[c]);
                d[c] = T::sub(m1[c], m2[c]);
                const F t = T::add(T::mul(s[c], s[c]), T::mul(d[c], d[c]));
                var[c] = T::max(T::add(T::add(T::set(k.k0[c]), T::mul(s[c], T::set(k.k1[c]))), T::mul(t, T::set(k.k2[c]))),
                                T::set(k.vfloor));
                den[c] = T::add(T::mul(s[c], s[c]), T::mul(T::set(k.shrink2), var[c]));
                clip[c] = T::ge(T::max(m1[c], m2[c]), T::set(255.0f));
            }
            const F gb = T::mul(den[1], den[2]), rb = T::mul(den[0], den[2]), rg = T::mul(den[0], den[1]);
            const F inv = T::div(T::set(1.0f), T::mul(den[0], gb));
            const F zero = T::set(0.0f);
            F q[3] = {T::mul(T::mul(s[0], gb), inv), T::mul(T::mul(s[1], rb), inv), T::mul(T::mul(s[2], rg), inv)};
            F r[3], rv[3];
            for (int c = 0; c < 3; ++c) {
                q[c] = T::select(clip[c], zero, q[c]);
                r[c] = T::mul(d[c], q[c]);
                rv[c] = T::mul(T::mul(var[c], q[c]), q[c]);
            }
            // Raw chroma and its channels' variances; light_row() pools and gates them.
            T::store(x1 + i, T::sub(r[0], T::mul(T::add(r[1], r[2]), T::set(0.5f))));
            T::store(y1 + i, T::mul(T::set(0.8660254f), T::sub(r[1], r[2])));
            T::store(x2 + i, rv[0]), T::store(y2 + i, rv[1]), T::store(conf + i, rv[2]);
        };
        // A layer whose vector is a pair (NEON: two float32x4_t) computes
        // each half on its own, so half as many values are live at once.
        auto at = [&]<class T>(T tag, int i) __attribute__((always_inline)) {
            if constexpr (requires { typename T::Half; }) {
                using H = typename T::Half;
                typename H::F m1[2][3], m2[2][3];
                T::load_rgb_halves(rgb1 + 3 * i, bgr1, m1);
                T::load_rgb_halves(rgb2 + 3 * i, bgr2, m2);
                light(H{}, i, m1[0], m2[0]);
                light(H{}, i + H::kLanes, m1[1], m2[1]);
            } else {
                typename T::F c1[3], c2[3];
                T::load_rgb(rgb1 + 3 * i, bgr1, c1[0], c1[1], c1[2]);
                T::load_rgb(rgb2 + 3 * i, bgr2, c2[0], c2[1], c2[2]);
                light(tag, i, c1, c2);
            }
        };
        int i = 0;
        for (; i + V::kLanes <= w; i += V::kLanes) at(V{}, i);
        if (i < w && w >= V::kLanes) at(V{}, w - V::kLanes);
        else
            for (; i < w; ++i) at(simd::Scalar{}, i);
        return;
    }
    int i = 0;
    for (; i + V::kLanes <= w; i += V::kLanes) block(V{}, i);
    if (i < w && w >= V::kLanes) block(V{}, w - V::kLanes);
    else
        for (; i < w; ++i) block(simd::Scalar{}, i);
}

/// Method::TwoShot's second step, light_sharper() of one row: the
/// (1 2 1) x (1 2 1) sums of the raw chroma rows a, b (up, mid, down) and the
/// (1 4 1) x (1 4 1) sums of the channels' variances (v[3 c + i]: channel c,
/// row i; every plane of a row is the row's record plus a multiple of the
/// stride, P when it is known at compile time), borders replicated, rows
/// first (into the scratch rows `vs`, 5 planes `stride` floats apart), then
/// columns; the sharp sums from them and
/// the centre pixels; then the margins of both (light_sharper()), the larger
/// kept, then the four three-pixel lines' (NoiseAware::lines), and the
/// debiased confidence. M2's chroma is M1's negated, so no
/// kernel tests it for this method (its test is M1's): its rows are not
/// written.
template <class V, int P, bool Correlated>
void light_impl(const Config& cfg, const float* const rows[3], int w, float* vs, int stride_in, float* x1, float* y1,
                float* conf) {
    // With P > 0 the planes' offsets are constants, so the loop keeps three
    // row pointers, not 15, and reloads none of them.
    const int stride = P > 0 ? P : stride_in;
    const float* const a[3] = {rows[0], rows[1], rows[2]};
    const float* const b[3] = {a[0] + stride, a[1] + stride, a[2] + stride};
    const float* v[9];
    for (int c = 0; c < 3; ++c)
        for (int i = 0; i < 3; ++i) v[3 * c + i] = a[i] + (2 + c) * stride;
    float* const va = vs;
    float* const vb = vs + stride;
    float* const vv[3] = {vs + 2 * stride, vs + 3 * stride, vs + 4 * stride};
    {
        auto col = [&]<class T>(T, int x) {
            const auto t2 = T::set(2.0f), t4 = T::set(4.0f);
            T::store(va + x, T::add(T::add(T::load(a[0] + x), T::mul(t2, T::load(a[1] + x))), T::load(a[2] + x)));
            T::store(vb + x, T::add(T::add(T::load(b[0] + x), T::mul(t2, T::load(b[1] + x))), T::load(b[2] + x)));
            for (int c = 0; c < 3; ++c)
                T::store(vv[c] + x, T::add(T::add(T::load(v[3 * c] + x), T::mul(t4, T::load(v[3 * c + 1] + x))),
                                           T::load(v[3 * c + 2] + x)));
        };
        int x = 0;
        for (; x + V::kLanes <= w; x += V::kLanes) col(V{}, x);
        if (x < w && w >= V::kLanes) col(V{}, w - V::kLanes);
        else
            for (; x < w; ++x) col(simd::Scalar{}, x);
    }
    const float two_sig2 = 2.0f * cfg.na.sig2;
    const float t_broad = two_sig2 * (1.0f / 256.0f), t_sharp = two_sig2 * kSharpNorm2, t_line = (2.0f * cfg.na.line_sig2()) * kLineNorm2;
    const bool lines = cfg.na.lines;
    constexpr bool correlated = Correlated; // NoiseAware::correlated: the pooling ratios' products (else all 1)
    auto block = [&]<class T>(T, int x, bool border) __attribute__((always_inline)) {
        using F = typename T::F;
        using M = typename T::M;
        auto load = [&](const float* r, int xx) __attribute__((always_inline)) {
            if (border) return T::set(r[std::clamp(xx, 0, w - 1)]);
            return T::load(r + xx);
        };
        auto sum = [&](const float* p, float mid) {
            return T::add(T::add(load(p, x - 1), T::mul(T::set(mid), load(p, x))), load(p, x + 1));
        };
        const F zero = T::set(0.0f);
        // margin_parts() of light_sharper(), lane by lane: n, q and x > 0.
        auto margin = [&](F ca, F cb, const F s[3], float t, F& n, F& q, M& valid) {
            const F bb = T::mul(cb, cb);
            const F c2 = T::add(T::mul(ca, ca), bb);
            const F ha = T::mul(T::set(0.8660254f), ca), hb = T::mul(T::set(0.5f), cb);
            const F u1 = T::add(ha, hb), u2 = T::sub(ha, hb);
            q = T::add(T::add(T::mul(s[0], bb), T::mul(s[1], T::mul(u1, u1))), T::mul(s[2], T::mul(u2, u2)));
            const F xs = T::add(T::mul(s[0], T::add(s[1], s[2])), T::mul(s[1], s[2]));
            n = T::mul(c2, T::sub(q, T::mul(T::set(0.75f * t), xs)));
            valid = T::gt(xs, zero);
        };
        const F sa = sum(va, 2.0f), sb = sum(vb, 2.0f);
        F sv[3], ss[3];
        for (int c = 0; c < 3; ++c) {
            sv[c] = sum(vv[c], 4.0f);
            ss[c] = T::add(sv[c], T::mul(T::set(kSharpVarCentre), load(v[3 * c + 1], x)));
            if constexpr (correlated) ss[c] = T::mul(ss[c], T::set(cfg.na.sharp_ratio[c]));
        }
        const F ea = T::mul(sa, T::set(1.0f / 16.0f)), eb = T::mul(sb, T::set(1.0f / 16.0f));
        const F tl = T::set(kSharpCentre), tn = T::set(kSharpNorm);
        const F as = T::mul(T::add(sa, T::mul(tl, load(a[1], x))), tn);
        const F bs = T::mul(T::add(sb, T::mul(tl, load(b[1], x))), tn);
        F nb, qb, ns, qs;
        M vb_ok, vs_ok;
        margin(ea, eb, sv, t_broad, nb, qb, vb_ok);
        margin(as, bs, ss, t_sharp, ns, qs, vs_ok);
        const M sig = T::land(vb_ok, T::gt(nb, zero));
        const F n = T::select(sig, nb, zero), q = T::select(sig, qb, T::set(1.0f));
        // The sharp pooling's estimate where its margin over the noise is larger (compared without a division).
        const M sharp = T::land(vs_ok, T::gt(T::mul(ns, q), T::mul(n, qs)));
        F oa = T::select(sharp, as, T::select(sig, ea, zero)), ob = T::select(sharp, bs, T::select(sig, eb, zero));
        F bn = T::select(sharp, ns, n), bq = T::select(sharp, qs, q);
        if (lines) {
            // The four three-pixel lines, in light_sharper()'s order: rows (of up, mid, down) and column
            // offsets of p- and p+; each sum (p- + centre) + p+. The one whose chroma sum is the longest
            // (ties: the earlier) is tested.
            static constexpr int kRow[4][2] = {{1, 1}, {0, 2}, {0, 2}, {2, 0}};
            static constexpr int kCol[4][2] = {{-1, 1}, {0, 0}, {-1, 1}, {-1, 1}};
            auto line = [&](int i, const float* const* r) __attribute__((always_inline)) {
                return T::add(T::add(load(r[kRow[i][0]], x + kCol[i][0]), load(r[1], x)), load(r[kRow[i][1]], x + kCol[i][1]));
            };
            const float* const vr[3][3] = {{v[0], v[1], v[2]}, {v[3], v[4], v[5]}, {v[6], v[7], v[8]}};
            F la = line(0, a), lb = line(0, b);
            F best_c2 = T::add(T::mul(la, la), T::mul(lb, lb));
            F lv[3] = {line(0, vr[0]), line(0, vr[1]), line(0, vr[2])};
            F diagonal = zero; // 1 where a diagonal line is the longest (its variance ratios apply)
#pragma GCC unroll 4
            for (int i = 1; i < 4; ++i) {
                const F ia = line(i, a), ib = line(i, b);
                const F c2 = T::add(T::mul(ia, ia), T::mul(ib, ib));
                const M longer = T::gt(c2, best_c2);
                best_c2 = T::select(longer, c2, best_c2);
                la = T::select(longer, ia, la), lb = T::select(longer, ib, lb);
                for (int c = 0; c < 3; ++c) lv[c] = T::select(longer, line(i, vr[c]), lv[c]);
                if constexpr (correlated) diagonal = T::select(longer, T::set(i >= 2 ? 1.0f : 0.0f), diagonal);
            }
            if constexpr (correlated) {
                const M diag = T::gt(diagonal, T::set(0.5f));
                for (int c = 0; c < 3; ++c)
                    lv[c] = T::mul(lv[c], T::select(diag, T::set(cfg.na.line_ratio[1][c]), T::set(cfg.na.line_ratio[0][c])));
            }
            const F third = T::set(kLineNorm);
            la = T::mul(la, third), lb = T::mul(lb, third);
            F nl, ql;
            M ok;
            margin(la, lb, lv, t_line, nl, ql, ok);
            const M better = T::land(ok, T::gt(T::mul(nl, bq), T::mul(bn, ql)));
            bn = T::select(better, nl, bn), bq = T::select(better, ql, bq);
            oa = T::select(better, la, oa), ob = T::select(better, lb, ob);
        }
        T::store(x1 + x, oa), T::store(y1 + x, ob);
        T::store(conf + x, T::sqrt(T::div(bn, bq)));
    };
    block(simd::Scalar{}, 0, true);
    int x = 1;
    for (; x + V::kLanes <= w - 1; x += V::kLanes) block(V{}, x, false);
    // The tail: one more vector overlapping the last (same values again).
    if (x < w - 1 && w - 1 - V::kLanes >= 1) block(V{}, w - 1 - V::kLanes, false), x = w - 1;
    for (; x < w; ++x) block(simd::Scalar{}, x, true);
}

/// light_impl() with the record stride at compile time where it is one of
/// fast_types.hpp's, as ring8_row() does, and the pooling ratios' products
/// only where they are not all 1 (NoiseAware::correlated).
template <class V, bool C>
void light_strided(const Config& cfg, const float* const rows[3], int w, float* vs, int stride, float* x1, float* y1,
                   float* conf) {
    switch (stride) {
    case kPlaneStrides[0]: return light_impl<V, kPlaneStrides[0], C>(cfg, rows, w, vs, stride, x1, y1, conf);
    case kPlaneStrides[1]: return light_impl<V, kPlaneStrides[1], C>(cfg, rows, w, vs, stride, x1, y1, conf);
    case kPlaneStrides[2]: return light_impl<V, kPlaneStrides[2], C>(cfg, rows, w, vs, stride, x1, y1, conf);
    default: return light_impl<V, 0, C>(cfg, rows, w, vs, stride, x1, y1, conf);
    }
}
template <class V>
void light_row(const Config& cfg, const float* const rows[3], int w, float* vs, int stride, float* x1, float* y1, float*,
               float*, float* conf) {
    if (cfg.na.correlated) return light_strided<V, true>(cfg, rows, w, vs, stride, x1, y1, conf);
    light_strided<V, false>(cfg, rows, w, vs, stride, x1, y1, conf);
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
    const auto two = V::set(2.0f), quarter = V::set(0.25f);
    auto vec = [&](int x) {
        const auto a = V::load(up + x - 1), b = V::load(up + x), c = V::load(up + x + 1);
        const auto d = V::load(mid + x - 1), f = V::load(mid + x + 1);
        const auto g = V::load(dn + x - 1), hh = V::load(dn + x), i = V::load(dn + x + 1);
        const auto ex = V::mul(V::sub(V::add(V::add(c, V::mul(two, f)), i), V::add(V::add(a, V::mul(two, d)), g)), quarter);
        const auto ey = V::mul(V::sub(V::add(V::add(g, V::mul(two, hh)), i), V::add(V::add(a, V::mul(two, b)), c)), quarter);
        V::store(gx + x, ex);
        V::store(gy + x, ey);
        V::store(mag + x, V::add(V::mul(ex, ex), V::mul(ey, ey)));
    };
    int x = 1;
    for (; x + V::kLanes <= w - 1; x += V::kLanes) vec(x);
    // The tail: one more vector overlapping the last (same values again).
    if (x < w - 1 && w - 1 - V::kLanes >= 1) vec(w - 1 - V::kLanes), x = w - 1;
    for (; x < w; ++x) one(x);
}

/// gradient_nms(), lane by lane: keeps the lanes of `m` whose gradient
/// magnitude is a maximum across the edge. The neighbour pair is chosen per
/// lane by the octant of the gradient; magnitudes come from the Sobel row
/// kernel's M = gx^2 + gy^2 plane.
template <class T>
[[gnu::always_inline]] inline typename T::M across_gradient(const RowSet& rs, int x, typename T::F gxc, typename T::F gyc, typename T::M m) {
    using F = typename T::F;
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
    return T::gt_and(T::ge_and(T::gt_and(m, c, T::set(0.0f)), c, fwd), c, back);
}

/// The live lanes whose gradient can reach low and, with thinning, that are
/// maxima across the edge; none when the gate alone leaves no lane.
template <class T>
[[gnu::always_inline]] inline typename T::M gated_lanes(const Config& cfg, const RowSet& rs, int x, typename T::F gxc,
                                                        typename T::F gyc, typename T::M live) {
    const auto gate = T::ge_and(live, T::load(rs.mag[1] + x), T::set(cfg.gate2));
    if (!cfg.thin || !T::any(gate)) return gate;
    return across_gradient<T>(rs, x, gxc, gyc, gate);
}

/// The reference's projection n . g of the gradient at (x + dx, row dy),
/// lane by lane. kind 1 / 2 (n = (1, 0) / (0, 1)) read gx / gy alone: the
/// reference's 1 * gx + 0 * gy has the same value (up to the sign of a zero,
/// which no comparison sees).
template <class T>
[[gnu::always_inline]] inline typename T::F projection(const RowSet& rs, int x, int dx, int dy, int kind, typename T::F nx, typename T::F ny) {
    if (kind == 1) return T::load(rs.gx[1 + dy] + x + dx);
    if (kind == 2) return T::load(rs.gy[1 + dy] + x + dx);
    return T::add(T::mul(nx, T::load(rs.gx[1 + dy] + x + dx)), T::mul(ny, T::load(rs.gy[1 + dy] + x + dx)));
}

/// The reference's bilinear NMS sample of the projection; a zero weight adds
/// exactly nothing there, so its far row or column is not read here.
template <class T>
[[gnu::always_inline]] inline typename T::F nms_sample(const RowSet& rs, int x, int x0, int y0, float fx, float fy, int kind, typename T::F nx,
                         typename T::F ny) {
    using F = typename T::F;
    auto lerp_row = [&](int yy) {
        const F a = projection<T>(rs, x, x0, yy, kind, nx, ny);
        if (fx == 0.0f) return a;
        return T::add(a, T::mul(T::set(fx), T::sub(projection<T>(rs, x, x0 + 1, yy, kind, nx, ny), a)));
    };
    const F top = lerp_row(y0);
    if (fy == 0.0f) return top;
    return T::add(top, T::mul(T::set(fy), T::sub(lerp_row(y0 + 1), top)));
}

/// Step 6, the color check of direction d on the lanes of `cand`: the k
/// pixels on the shadow side have the shadow hue in M1 and its complement in
/// M2 (two-shot), or the hue and enough saturation (single-shot).
template <class T>
[[gnu::always_inline]] inline typename T::M color_check(const Config& cfg, const RowSet& rs, const DirSpec& d, int x, int w, bool check_cols,
                          typename T::M cand) {
    using F = typename T::F;
    const int K = rs.k_half;
    const F zero = T::set(0.0f), c2 = T::set(cfg.cos_tol * cfg.cos_tol);
    // hexagon_hue_within(), lane by lane, for the hue (ex, ey) or its opposite.
    auto hue_within = [&](typename T::M m, F px, F py, F ex, F ey, bool opposite) {
        F dot = T::add(T::mul(px, ex), T::mul(py, ey));
        if (opposite) dot = T::neg(dot); // (-ex) px + (-ey) py, exactly
        if (cfg.cos_tol == 0.0f) return T::gt_and(m, dot, zero);
        const F bound = T::mul(c2, T::add(T::mul(px, px), T::mul(py, py)));
        const F dd = T::mul(dot, dot);
        if (cfg.cos_tol > 0.0f) return T::gt_and(T::gt_and(m, dot, zero), dd, bound);
        return T::land(m, T::lor(T::gt(dot, zero), T::gt(bound, dd)));
    };
    const F hx = T::set(d.hx), hy = T::set(d.hy);
    for (int i = 0; i < cfg.k; ++i) {
        const int dy = d.q_dy[i], dx = d.q_dx[i];
        const float* row_x1 = rs.x1[K + dy];
        if (!row_x1 || (check_cols && (x + dx < 0 || x + dx >= w))) return T::none_mask();
        const int q = x + dx;
        cand = hue_within(cand, T::load(row_x1 + q), T::load(rs.y1[K + dy] + q), hx, hy, false);
        // Method::TwoShot's M2 chroma is M1's negated, exactly, so its test is M1's: skipped.
        if (cfg.two_shot) {
            if (!cfg.noise_aware)
                cand = hue_within(cand, T::load(rs.x2[K + dy] + q), T::load(rs.y2[K + dy] + q), hx, hy, true);
        } else
            cand = T::gt_and(cand, T::load(rs.conf[K + dy] + q), T::set(cfg.min_saturation));
    }
    return cand;
}

/// Writes the lanes with a direction (best > 0) into the row's strength and
/// label and appends their indices.
template <class T>
[[gnu::always_inline]] inline void emit(const Config& cfg, int x, int y, int w, typename T::F best,
                                        typename T::F lab, std::uint8_t* labels, float* strength, Candidates& out) {
    std::uint32_t bits = T::bits(T::gt(best, T::set(0.0f)));
    if (!bits) return;
    float sb[T::kLanes], lb[T::kLanes];
    T::store_lanes(sb, best);
    T::store_lanes(lb, lab);
    for (; bits; bits &= bits - 1) {
        const int l = __builtin_ctz(bits);
        strength[x + l] = sb[l];
        const bool weak = sb[l] < cfg.high;
        labels[x + l] = static_cast<std::uint8_t>(static_cast<std::uint8_t>(lb[l]) | (weak ? kWeakBit : 0));
        if (weak) out.push(y * w + x + l);
    }
}

/// The product's ring (Config::ring8): 8 LEDs at 0, 45, .., 315 degrees, the
/// two-shot color check with k = 1 and a 90 degree tolerance. The same steps
/// as axis_row() with the ring's geometry fixed at compile time: axis 0 is
/// n = (1, 0), axis 1 the diagonal n = (c, c), axis 2 n = (0, 1), axis 3
/// n = (-c, c); every NMS sample and color-check pixel is one of the 8
/// neighbours, so nothing is interpolated and nothing is outside the image.
template <class V, bool Thin, bool Aligned, int P, bool OneChroma = false>
void ring8_impl(const Config& cfg, const RowSet& rs, int y, int w, std::uint8_t* labels, float* strength,
                Candidates& out) {
    using F = typename V::F;
    using M = typename V::M;
    const int K = rs.k_half;
    // Every plane of a row from one pointer, at constant offsets (the
    // records of fast_types.hpp, P floats apart), so the loop keeps six row
    // pointers.
    const float *g0 = rs.gx[0], *g1 = rs.gx[1], *g2 = rs.gx[2];
    const float *gx0 = g0, *gx1 = g1, *gx2 = g2;
    const float *gy0 = g0 + P, *gy1 = g1 + P, *gy2 = g2 + P;
    const float* mag1 = g1 + 2 * P;
    const float* c[3] = {rs.x1[K - 1], rs.x1[K], rs.x1[K + 1]};
    struct Plane {
        const float* const* rows;
        int offset;
        const float* at(int dy, int q) const { return rows[1 + dy] + offset + q; }
    };
    const Plane a1{c, 0}, b1{c, P}, a2{c, 2 * P}, b2{c, 3 * P};
    const F zero = V::set(0.0f), low = V::set(cfg.low), high = V::set(cfg.high);
    const F c1x = V::set(cfg.dirs[1].nx), c1y = V::set(cfg.dirs[1].ny);
    const F c3x = V::set(cfg.dirs[3].nx), c3y = V::set(cfg.dirs[3].ny);
    int* bx = out.block_x.data();
    std::uint32_t* bb = out.block_bits.data();

    // Pass 1, without branches: the blocks whose gradient can reach low
    // (the caller guarantees w >= kLanes + 2; the row's tail is one block
    // overlapping its predecessor, with those lanes not live).
    const int last = w - 1;
    int n = 0;
    {
        const F gate2 = V::set(cfg.gate2);
        int x = 1;
        for (; x + V::kLanes <= last; x += V::kLanes) {
            const std::uint32_t b = V::bits(V::ge(V::load(mag1 + x), gate2));
            bx[n] = x, bb[n] = b, n += b != 0;
        }
        if (x < last) {
            const int at = last - V::kLanes;
            const std::uint32_t b = V::bits(V::ge_and(V::lnot(V::first_lanes(x - at)), V::load(mag1 + at), gate2));
            bx[n] = at, bb[n] = b, n += b != 0;
        }
    }
    // ... then of those, the lanes that are maxima across the edge.
    if constexpr (Thin) {
        int kept = 0;
        for (int i = 0; i < n; ++i) {
            const int x = bx[i];
            const std::uint32_t b = V::bits(
                across_gradient<V>(rs, x, V::load(gx1 + x), V::load(gy1 + x), V::from_bits(bb[i])));
            bx[kept] = x, bb[kept] = b, kept += b != 0;
        }
        n = kept;
    }

    // Pass 2, again without branches, per listed block: every axis, both of
    // its directions.
    // Color check of direction d at the neighbour (dx, dy): the hue of d in
    // M1 (a hx + b hy > 0) and its complement in M2 (a hx + b hy < 0), as
    // a hx > b (-hy) and a hx < b (-hy): the rounded sum of two floats has
    // the sign of their exact sum, so this is the reference's test exactly.
    // With aligned hues, directions 0, 2, 4, 6 have the hue vectors (1, 0),
    // (0, 1), (-1, 0), (0, -1): the products are a component and a signed
    // zero, so the test is that component's sign. OneChroma (Method::TwoShot):
    // M2's chroma is M1's negated, exactly, so its test is M1's and is skipped.
    auto color = [&](M m, int d, int x, int dx, int dy) __attribute__((always_inline)) {
        const int q = x + dx;
        if constexpr (Aligned) {
            if (d % 2 == 0) {
                const Plane& p1 = d % 4 == 0 ? a1 : b1; // d = 0, 4: a; d = 2, 6: b
                const Plane& p2 = d % 4 == 0 ? a2 : b2;
                const F c1 = V::load(p1.at(dy, q));
                if constexpr (OneChroma) {
                    if (d < 4) return V::gt_and(m, c1, zero);
                    return V::lt_and(m, c1, zero);
                }
                const F c2 = V::load(p2.at(dy, q));
                if (d < 4) return V::lt_and(V::gt_and(m, c1, zero), c2, zero);
                return V::gt_and(V::lt_and(m, c1, zero), c2, zero);
            }
        }
        const DirSpec& s = cfg.dirs[static_cast<std::size_t>(d)];
        const F hx = V::set(s.hx), nhy = V::set(s.nhy);
        const M in1 = V::gt_and(m, V::mul(V::load(a1.at(dy, q)), hx), V::mul(V::load(b1.at(dy, q)), nhy));
        if constexpr (OneChroma) return in1;
        return V::lt_and(in1, V::mul(V::load(a2.at(dy, q)), hx), V::mul(V::load(b2.at(dy, q)), nhy));
    };
    auto diag = [&](F cx, F cy, const float* gxr, const float* gyr, int q) __attribute__((always_inline)) {
        return V::add(V::mul(cx, V::load(gxr + q)), V::mul(cy, V::load(gyr + q)));
    };
    int* index = out.index.data() + out.count;
    const F weak_bit = V::set(static_cast<float>(kWeakBit));
    const int row = y * w;
    for (int i = 0; i < n; ++i) {
        const int x = bx[i];
        const F gxc = V::load(gx1 + x), gyc = V::load(gy1 + x);
        const M across = V::from_bits(bb[i]);
        F m[4];
        m[0] = gxc;
        m[1] = V::add(V::mul(c1x, gxc), V::mul(c1y, gyc));
        m[2] = gyc;
        m[3] = V::add(V::mul(c3x, gxc), V::mul(c3y, gyc));
        // v[d]: direction d's projection where it passes NMS and the color
        // check, else 0. The reference also requires v[d] >= low (> 0): that
        // test moves after the choice, since the strongest passing direction
        // is at least low exactly when some passing direction is.
        F v[8];
#pragma GCC unroll 4
        for (int a = 0; a < 4; ++a) {
            // pos (direction a): m >= S(p + s) and m > S(p - s); neg
            // (direction a + 4, projection -m, its p + s being our p - s):
            // m <= S(p - s) and m < S(p + s).
            F ss, so;
            int sx, sy; // the shadow-side neighbour of direction a
            switch (a) {
            case 0: ss = V::load(gx1 + x + 1), so = V::load(gx1 + x - 1), sx = 1, sy = 0; break;
            case 1: ss = diag(c1x, c1y, gx2, gy2, x + 1), so = diag(c1x, c1y, gx0, gy0, x - 1), sx = 1, sy = 1; break;
            case 2: ss = V::load(gy2 + x), so = V::load(gy0 + x), sx = 0, sy = 1; break;
            default: ss = diag(c3x, c3y, gx2, gy2, x - 1), so = diag(c3x, c3y, gx0, gy0, x + 1), sx = -1, sy = 1; break;
            }
            const M pos = V::gt_and(V::ge(m[a], ss), m[a], so);
            const M ng = V::lt_and(V::le(m[a], so), m[a], ss);
            v[a] = V::select(color(pos, a, x, sx, sy), m[a], zero);
            v[a + 4] = V::select(color(ng, a + 4, x, -sx, -sy), V::neg(m[a]), zero);
        }
        // The strongest, the first in ring order on ties, as a tree (short
        // dependency chains): a later subtree wins only when strictly greater.
        struct Pick {
            F v, lab;
        };
        auto pick = [&](Pick lo, Pick hi) __attribute__((always_inline)) {
            const M take = V::gt(hi.v, lo.v);
            return Pick{V::select(take, hi.v, lo.v), V::select(take, hi.lab, lo.lab)};
        };
        auto leaf = [&](int d) __attribute__((always_inline)) {
            return Pick{v[d], V::set(cfg.dirs[static_cast<std::size_t>(d)].label)};
        };
        const Pick top = pick(pick(pick(leaf(0), leaf(1)), pick(leaf(2), leaf(3))),
                              pick(pick(leaf(4), leaf(5)), pick(leaf(6), leaf(7))));
        const M cand = V::ge_and(across, top.v, low);
        const F best = V::select(cand, top.v, zero);
        F lab = V::select(cand, top.lab, zero);
        // Write out, weak candidates marked in the label and listed for the
        // hysteresis: lanes without a direction hold 0, and so does the
        // (cleared) row wherever this block is first, so max / or keep what
        // an overlapped block wrote.
        const M weak = V::lt_and(cand, best, high);
        lab = V::select(weak, V::add(lab, weak_bit), lab);
        V::store(strength + x, V::max(V::load(strength + x), best));
        V::store_u8_or(labels + x, lab);
        index += V::compress_index(index, weak, row + x);
    }
    out.count = static_cast<int>(index - out.index.data());
}

/// Runs block(T, x, live, check_cols) over the output pixels 1 .. w-2 of a
/// row: vector blocks where every color-check column is inside the image
/// (the last one overlapping its predecessor, with those lanes not live),
/// scalar ones near the left and right borders.
template <class V, class Block> void for_row_blocks(const Config& cfg, int w, Block&& block) {
    const int xa = std::max(1, -cfg.min_dx), xb = std::min(w - 1, w - cfg.max_dx);
    int x = 1;
    for (; x < xa && x < w - 1; ++x) block(simd::Scalar{}, x, true, true);
    const int first = x;
    for (; x + V::kLanes <= xb; x += V::kLanes) block(V{}, x, V::first_lanes(V::kLanes), false);
    if (V::kLanes > 1 && x < xb && xb - V::kLanes >= first) {
        const int at = xb - V::kLanes;
        block(V{}, at, V::lnot(V::first_lanes(x - at)), false);
        x = xb;
    }
    for (; x < w - 1; ++x) block(simd::Scalar{}, x, true, true);
}

/// Steps 4-6 for one output row, direction by direction: per direction the
/// projected Sobel, NMS along it and the color check, keeping the strongest
/// passing direction (the first in ties). Writes candidates into the row's
/// label and strength and appends their indices.
template <class V>
void direction_row(const Config& cfg, const RowSet& rs, int y, int w, std::uint8_t* labels, float* strength,
                   Candidates& out) {
    auto block = [&]<class T>(T, int x, typename T::M live, bool check_cols) {
        using F = typename T::F;
        const F gxc = T::load(rs.gx[1] + x), gyc = T::load(rs.gy[1] + x);
        const auto across = gated_lanes<T>(cfg, rs, x, gxc, gyc, live);
        if (!T::any(across)) return;
        F best = T::set(0.0f), lab = T::set(0.0f);
        // Directions some lane could take (projection >= low), as bits; the
        // loop below visits only those, in order, without further branches.
        const int nd = static_cast<int>(cfg.dirs.size());
        std::uint64_t viable = nd > 64 ? ~0ull : 0;
        if (nd <= 64)
            for (int i = 0; i < nd; ++i) {
                const DirSpec& d = cfg.dirs[static_cast<std::size_t>(i)];
                const F m = T::add(T::mul(T::set(d.nx), gxc), T::mul(T::set(d.ny), gyc));
                viable |= static_cast<std::uint64_t>(T::any(T::ge_and(across, m, T::set(cfg.low)))) << i;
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
            auto cand = T::gt_and(T::ge_and(T::gt_and(across, m, T::set(0.0f)), m, T::set(cfg.low)), m, best);
            cand = T::ge_and(cand, m, nms_sample<T>(rs, x, d.s_x0, d.s_y0, d.s_fx, d.s_fy, 0, nx, ny));
            cand = T::gt_and(cand, m, nms_sample<T>(rs, x, d.o_x0, d.o_y0, d.o_fx, d.o_fy, 0, nx, ny));
            cand = color_check<T>(cfg, rs, d, x, w, check_cols, cand);
            best = T::select(cand, m, best);
            lab = T::select(cand, T::set(d.label), lab);
        }
        emit<T>(cfg, x, y, w, best, lab, labels, strength, out);
    };
    for_row_blocks<V>(cfg, w, block);
}

/// The same as direction_row() for rings whose directions pair up into
/// exactly opposite axes (Config::axes): one projection m per axis serves
/// both directions (the opposite one's is -m exactly, and its NMS samples are
/// this one's negated), and an axis no lane can take is skipped whole. The
/// strongest direction is chosen in the reference's order: the axes' first
/// directions (lower ring index), then their opposites, strictly greater.
template <class V>
void axis_row(const Config& cfg, const RowSet& rs, int y, int w, std::uint8_t* labels, float* strength,
              Candidates& out) {
    const int na = static_cast<int>(cfg.axes.size());
    auto block = [&]<class T>(T, int x, typename T::M live, bool check_cols) {
        using F = typename T::F;
        using M = typename T::M;
        const F gxc = T::load(rs.gx[1] + x), gyc = T::load(rs.gy[1] + x);
        const M across = gated_lanes<T>(cfg, rs, x, gxc, gyc, live);
        if (!T::any(across)) return;
        const F zero = T::set(0.0f), low = T::set(cfg.low), nlow = T::set(-cfg.low);
        F best = zero, lab = zero;
        F m_of[kMaxAxes];
        M neg_ok[kMaxAxes];
        for (int a = 0; a < na; ++a) {
            const AxisSpec& ax = cfg.axes[static_cast<std::size_t>(a)];
            const DirSpec& d = cfg.dirs[static_cast<std::size_t>(ax.pos)];
            const F nx = T::set(d.nx), ny = T::set(d.ny);
            const F m = projection<T>(rs, x, 0, 0, ax.kind, nx, ny);
            M pos = T::ge_and(across, m, low), neg = T::le_and(across, m, nlow);
            if (!cfg.low_positive) pos = T::gt_and(pos, m, zero), neg = T::lt_and(neg, m, zero);
            m_of[a] = m;
            neg_ok[a] = T::none_mask();
            if (!T::any(T::lor(pos, neg))) continue;
            // pos: m >= S(p + s) and m > S(p - s); neg (-m against the
            // negated samples, its p + s being our p - s): m <= S(p - s), m < S(p + s).
            const F ss = nms_sample<T>(rs, x, d.s_x0, d.s_y0, d.s_fx, d.s_fy, ax.kind, nx, ny);
            const F so = nms_sample<T>(rs, x, d.o_x0, d.o_y0, d.o_fx, d.o_fy, ax.kind, nx, ny);
            pos = T::gt_and(T::ge_and(pos, m, ss), m, so);
            neg = T::lt_and(T::le_and(neg, m, so), m, ss);
            if (T::any(pos)) {
                pos = T::gt_and(color_check<T>(cfg, rs, d, x, w, check_cols, pos), m, best);
                best = T::select(pos, m, best);
                lab = T::select(pos, T::set(d.label), lab);
            }
            if (T::any(neg))
                neg_ok[a] = color_check<T>(cfg, rs, cfg.dirs[static_cast<std::size_t>(ax.neg)], x, w, check_cols, neg);
        }
        for (int a = 0; a < na; ++a) {
            if (!T::any(neg_ok[a])) continue;
            const F m = T::neg(m_of[a]);
            const M take = T::gt_and(neg_ok[a], m, best);
            best = T::select(take, m, best);
            lab = T::select(take, T::set(cfg.dirs[static_cast<std::size_t>(cfg.axes[static_cast<std::size_t>(a)].neg)].label), lab);
        }
        emit<T>(cfg, x, y, w, best, lab, labels, strength, out);
    };
    for_row_blocks<V>(cfg, w, block);
}

/// A copy of n floats that bypasses the caches where the layer can (the
/// output confidence plane is not read again by the extractor).
template <class V> void stream_row(float* dst, const float* src, int n) {
    if constexpr (requires { V::stream(dst, V::load(src)); }) {
        int i = 0;
        for (; i < n && (reinterpret_cast<std::uintptr_t>(dst + i) % (4 * V::kLanes)) != 0; ++i) dst[i] = src[i];
        for (; i + V::kLanes <= n; i += V::kLanes) V::stream(dst + i, V::load(src + i));
        for (; i < n; ++i) dst[i] = src[i];
    } else {
        std::memcpy(dst, src, sizeof(float) * static_cast<std::size_t>(n));
    }
}
template <class V> void stream_fence() {
    if constexpr (requires { V::fence(); }) V::fence();
}

/// ring8_impl() for the thinning, hue and record-stride settings; rows
/// narrower than a vector and its two border pixels go through axis_row().
template <class V>
void ring8_row(const Config& cfg, const RowSet& rs, int y, int w, std::uint8_t* labels, float* strength,
               Candidates& out) {
    if (w < V::kLanes + 2) return axis_row<V>(cfg, rs, y, w, labels, strength, out);
    auto with_stride = [&]<int P>() {
        if (cfg.noise_aware) { // M1's chroma tested only (light_row() writes no M2 rows)
            if (cfg.thin) {
                if (cfg.aligned_hues) return ring8_impl<V, true, true, P, true>(cfg, rs, y, w, labels, strength, out);
                return ring8_impl<V, true, false, P, true>(cfg, rs, y, w, labels, strength, out);
            }
            if (cfg.aligned_hues) return ring8_impl<V, false, true, P, true>(cfg, rs, y, w, labels, strength, out);
            return ring8_impl<V, false, false, P, true>(cfg, rs, y, w, labels, strength, out);
        }
        if (cfg.aligned_hues) {
            if (cfg.thin) return ring8_impl<V, true, true, P>(cfg, rs, y, w, labels, strength, out);
            return ring8_impl<V, false, true, P>(cfg, rs, y, w, labels, strength, out);
        }
        if (cfg.thin) return ring8_impl<V, true, false, P>(cfg, rs, y, w, labels, strength, out);
        ring8_impl<V, false, false, P>(cfg, rs, y, w, labels, strength, out);
    };
    switch (record_stride(w)) {
    case kPlaneStrides[0]: return with_stride.template operator()<kPlaneStrides[0]>();
    case kPlaneStrides[1]: return with_stride.template operator()<kPlaneStrides[1]>();
    case kPlaneStrides[2]: return with_stride.template operator()<kPlaneStrides[2]>();
    default: return axis_row<V>(cfg, rs, y, w, labels, strength, out);
    }
}

} // namespace
} // namespace rfcam::fast
