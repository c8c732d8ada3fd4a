// SPDX-License-Identifier: MIT
// Edge-map scoring with greedy one-to-one matching by distance.
#include "edge_score.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <vector>

namespace rfcam {

EdgeScore score_edges(ConstByteView labels, ConstByteView gt_edges, ConstByteView gt_labels, int n_leds,
                      double tolerance_px) {
    EdgeScore s;
    const int w = labels.width, h = labels.height;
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
            if (gt_edges.at(x, y)) gt_index[static_cast<std::size_t>(y) * w + x] = s.truth++;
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
