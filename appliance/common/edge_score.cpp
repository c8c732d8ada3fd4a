// SPDX-License-Identifier: MIT
// Edge-map scoring: both maps thinned to one-pixel 8-connected lines, then
// greedy one-to-one matching by distance.
#include "edge_score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <vector>

namespace rfcam {

namespace {

/// A 0/1 copy of a mask with a one-pixel background border, so that the
/// 3x3 neighbourhood of every mask pixel is in range.
class Binary {
public:
    explicit Binary(ConstByteView m) : w_(m.width), h_(m.height), pw_(m.width + 2) {
        px_.assign(static_cast<std::size_t>(pw_) * static_cast<std::size_t>(h_ + 2), 0);
        for (int y = 0; y < h_; ++y)
            for (int x = 0; x < w_; ++x) px_[index(x, y)] = m.at(x, y) ? 1 : 0;
    }
    [[nodiscard]] int width() const { return w_; }
    [[nodiscard]] int height() const { return h_; }
    [[nodiscard]] std::size_t index(int x, int y) const {
        return static_cast<std::size_t>(y + 1) * static_cast<std::size_t>(pw_) + static_cast<std::size_t>(x + 1);
    }
    [[nodiscard]] bool on(std::size_t i) const { return px_[i] != 0; }
    void clear(std::size_t i) { px_[i] = 0; }
    /// The eight neighbours of pixel i, clockwise from north: N, NE, E, SE, S, SW, W, NW
    /// (p2..p9 in Zhang-Suen / Guo-Hall notation).
    void ring(std::size_t i, int (&p)[8]) const {
        const std::size_t up = i - static_cast<std::size_t>(pw_), down = i + static_cast<std::size_t>(pw_);
        p[0] = px_[up], p[1] = px_[up + 1], p[2] = px_[i + 1], p[3] = px_[down + 1];
        p[4] = px_[down], p[5] = px_[down - 1], p[6] = px_[i - 1], p[7] = px_[up - 1];
    }

private:
    int w_, h_, pw_;
    std::vector<std::uint8_t> px_;
};

/// Values are 0/1. Number of 8-connected components of the foreground among the neighbours
/// that touch a background 4-neighbour (Yokoi's 8-connectivity number, Guo-Hall's
/// C(p)): 1 means removing the pixel neither splits its neighbours nor opens or
/// closes a hole.
int connectivity(const int (&p)[8]) {
    const int n = p[0], ne = p[1], e = p[2], se = p[3], s = p[4], sw = p[5], w = p[6], nw = p[7];
    return ((1 - n) & (ne | e)) + ((1 - e) & (se | s)) + ((1 - s) & (sw | w)) + ((1 - w) & (nw | n));
}

/// Guo-Hall thinning (1989, algorithm A1), two parallel sub-iterations per
/// round until a round deletes nothing. Keeps endpoints (N(p) >= 2) and, unlike
/// Zhang-Suen, does not erase 2x2 blocks or two-pixel-thick diagonals.
int guo_hall(Binary& b) {
    int removed = 0;
    std::vector<std::size_t> doomed;
    for (bool changed = true; changed;) {
        changed = false;
        for (int sub = 0; sub < 2; ++sub) {
            doomed.clear();
            for (int y = 0; y < b.height(); ++y)
                for (int x = 0; x < b.width(); ++x) {
                    const std::size_t i = b.index(x, y);
                    if (!b.on(i)) continue;
                    int p[8];
                    b.ring(i, p);
                    const int n = p[0], ne = p[1], e = p[2], se = p[3], s = p[4], sw = p[5], w = p[6], nw = p[7];
                    if (connectivity(p) != 1) continue;
                    const int n1 = (nw | n) + (ne | e) + (se | s) + (sw | w);
                    const int n2 = (n | ne) + (e | se) + (s | sw) + (w | nw);
                    const int nn = std::min(n1, n2);
                    if (nn < 2 || nn > 3) continue;
                    const int m = sub == 0 ? ((s | sw | (1 - nw)) & w) : ((n | ne | (1 - se)) & e);
                    if (m == 0) doomed.push_back(i);
                }
            for (std::size_t i : doomed) b.clear(i);
            removed += static_cast<int>(doomed.size());
            changed = changed || !doomed.empty();
        }
    }
    return removed;
}

/// Sequential raster-order passes removing staircase corners: a pixel with two
/// orthogonal 4-neighbours (an L) whose shared diagonal is background, when its
/// removal keeps its neighbours 8-connected. Each removal is checked against
/// the pixels already removed, so of the two corner pixels of a step only the
/// first in raster order goes.
int drop_staircase_corners(Binary& b) {
    int removed = 0;
    for (bool changed = true; changed;) {
        changed = false;
        for (int y = 0; y < b.height(); ++y)
            for (int x = 0; x < b.width(); ++x) {
                const std::size_t i = b.index(x, y);
                if (!b.on(i)) continue;
                int p[8];
                b.ring(i, p);
                const int n = p[0], ne = p[1], e = p[2], se = p[3], s = p[4], sw = p[5], w = p[6], nw = p[7];
                const bool corner = (n && e && !ne) || (e && s && !se) || (s && w && !sw) || (w && n && !nw);
                if (!corner || connectivity(p) != 1) continue;
                b.clear(i);
                ++removed;
                changed = true;
            }
    }
    return removed;
}

int count_nonzero(ConstByteView m) {
    int n = 0;
    for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) n += m.at(x, y) != 0;
    return n;
}

Plane<std::uint8_t> copy_of(ConstByteView m) {
    Plane<std::uint8_t> out(m.width, m.height);
    for (int y = 0; y < m.height; ++y)
        for (int x = 0; x < m.width; ++x) out.at(x, y) = m.at(x, y);
    return out;
}

} // namespace

int thin_edge_mask(ByteView mask) {
    if (mask.empty()) return 0;
    Binary b(mask);
    int removed = 0;
    for (;;) {
        removed += guo_hall(b);
        const int corners = drop_staircase_corners(b);
        removed += corners;
        if (corners == 0) break; // Guo-Hall had already converged on what is left
    }
    for (int y = 0; y < mask.height; ++y)
        for (int x = 0; x < mask.width; ++x)
            if (!b.on(b.index(x, y))) mask.at(x, y) = 0;
    return removed;
}

int EdgeScore::width_class(float width_px) {
    return width_px < 2.0f ? 0 : width_px < 3.0f ? 1 : 2;
}

EdgeScore score_edges(ConstByteView labels_in, ConstByteView gt_in, ConstByteView gt_labels, int n_leds,
                      double tolerance_px, bool thin, ConstFloatView gt_width) {
    EdgeScore s;
    s.detected_raw = count_nonzero(labels_in);
    s.truth_raw = count_nonzero(gt_in);
    Plane<std::uint8_t> thin_labels, thin_gt;
    ConstByteView labels = labels_in, gt_edges = gt_in;
    if (thin) {
        thin_labels = copy_of(labels_in);
        thin_gt = copy_of(gt_in);
        thin_edge_mask(thin_labels.view());
        thin_edge_mask(thin_gt.view());
        labels = thin_labels.view();
        gt_edges = thin_gt.view();
    }
    const int w = labels.width, h = labels.height;
    const bool by_width = gt_width.data && gt_width.width == w && gt_width.height == h;
    const int r = static_cast<int>(std::floor(tolerance_px));
    const double r2 = tolerance_px * tolerance_px;
    struct Pair {
        int d2, det, gt;
    };
    std::vector<Pair> pairs;
    std::vector<int> det_index(static_cast<std::size_t>(w) * h, -1), gt_index(static_cast<std::size_t>(w) * h, -1);
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (labels.at(x, y)) det_index[static_cast<std::size_t>(y) * w + x] = s.detected++;
            if (gt_edges.at(x, y)) {
                gt_index[static_cast<std::size_t>(y) * w + x] = s.truth++;
                if (by_width) ++s.truth_by_width[EdgeScore::width_class(gt_width.at(x, y))];
            }
        }
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) {
            if (!labels.at(x, y)) continue;
            for (int dy = -r; dy <= r; ++dy)
                for (int dx = -r; dx <= r; ++dx) {
                    const int qx = x + dx, qy = y + dy;
                    if (qx < 0 || qy < 0 || qx >= w || qy >= h || !gt_edges.at(qx, qy)) continue;
                    if (dx * dx + dy * dy > r2) continue;
                    pairs.push_back({dx * dx + dy * dy, y * w + x, qy * w + qx});
                }
        }
    std::stable_sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d2 < b.d2; });
    std::vector<char> det_used(static_cast<std::size_t>(s.detected), 0), gt_used(static_cast<std::size_t>(s.truth), 0);
    int same = 0, near = 0;
    for (const Pair& p : pairs) {
        const int di = det_index[static_cast<std::size_t>(p.det)], gi = gt_index[static_cast<std::size_t>(p.gt)];
        if (det_used[static_cast<std::size_t>(di)] || gt_used[static_cast<std::size_t>(gi)]) continue;
        det_used[static_cast<std::size_t>(di)] = gt_used[static_cast<std::size_t>(gi)] = 1;
        ++s.matched;
        if (by_width) ++s.matched_by_width[EdgeScore::width_class(gt_width.at(p.gt % w, p.gt / w))];
        const int got = labels.data[(p.det / w) * labels.stride + p.det % w];
        const int want = gt_labels.data[(p.gt / w) * gt_labels.stride + p.gt % w];
        if (got >= 1 && got <= n_leds && want >= 1 && want <= n_leds) {
            ++s.labelled;
            const int d = std::abs(got - want) % n_leds;
            same += d == 0;
            near += std::min(d, n_leds - d) <= 1;
        }
    }
    s.precision = s.detected ? double(s.matched) / s.detected : 0.0;
    s.recall = s.truth ? double(s.matched) / s.truth : 0.0;
    s.f1 = s.precision + s.recall > 0 ? 2 * s.precision * s.recall / (s.precision + s.recall) : 0.0;
    s.orientation_accuracy = s.labelled ? double(same) / s.labelled : 0.0;
    s.orientation_within_one = s.labelled ? double(near) / s.labelled : 0.0;
    return s;
}

} // namespace rfcam
