// SPDX-License-Identifier: MIT
// Hysteresis by flood fill from strong candidates through 8-connected weak ones.
#include "rfcam/pipeline/hysteresis.hpp"

#include "rfcam/pipeline/directional.hpp"

#include <algorithm>
#include <cmath>

namespace rfcam {

ChainTest::ChainTest(const ChainRule& rule, std::span<const Vec2> steps) : rule_(rule), steps_(steps.begin(), steps.end()) {
    bridge_ = std::clamp(rule_.bridge_px, 0, kChainBridgeMaxPx);
    if (bridge_ < 2 || !enabled()) { // no reach without the chain rule (ChainRule)
        bridge_ = 0;
        return;
    }
    const int r = bridge_, side = 2 * r + 1, n = static_cast<int>(steps_.size());
    bridge_table_.assign(static_cast<std::size_t>(n) * n * side * side, 0);
    const double min_cos = std::cos(kChainBridgeDeg * 3.14159265358979323846 / 180.0);
    for (int a = 0; a < n; ++a)
        for (int b = 0; b < n; ++b) {
            const Vec2 na = steps_[static_cast<std::size_t>(a)], nb = steps_[static_cast<std::size_t>(b)];
            const double la = std::hypot(na.x, na.y), lb = std::hypot(nb.x, nb.y);
            if (la <= 0.0 || lb <= 0.0 || (na.x * nb.x + na.y * nb.y) / (la * lb) < min_cos) continue;
            for (int dy = -r; dy <= r; ++dy)
                for (int dx = -r; dx <= r; ++dx) {
                    if (std::max(std::abs(dx), std::abs(dy)) < 2) continue; // 8 neighbours join anyway
                    if (std::abs(dx * na.x + dy * na.y) / la > kChainBridgeAcrossPx ||
                        std::abs(dx * nb.x + dy * nb.y) / lb > kChainBridgeAcrossPx)
                        continue;
                    bridge_table_[((static_cast<std::size_t>(a) * n + b) * side + (dy + r)) * side + (dx + r)] = 1;
                }
        }
    bridge_offsets_.assign(static_cast<std::size_t>(n), {});
    for (int a = 0; a < n; ++a)
        for (int dy = -r; dy <= r; ++dy)
            for (int dx = -r; dx <= r; ++dx) {
                bool any = false;
                for (int b = 0; b < n && !any; ++b) any = bridges(dx, dy, a + 1, b + 1);
                if (any) bridge_offsets_[static_cast<std::size_t>(a)].push_back({dx, dy});
            }
}

bool ChainTest::drops(int x, int y, int label, ConstFloatView confidence) const {
    if (label < 1 || label > static_cast<int>(steps_.size())) return false;
    const Vec2 s = steps_[static_cast<std::size_t>(label - 1)];
    const int w = confidence.width, h = confidence.height;
    int qx, qy;
    if (!step_pixel(w, h, x, y, s, 1, qx, qy)) return false;
    float near = confidence.at(qx, qy);
    for (int j = 1; j <= rule_.reach; ++j) {
        int rx, ry;
        if (!step_pixel(w, h, x, y, s, j + 1, rx, ry)) return false;
        const float far = confidence.at(rx, ry);
        if (far < rule_.drop * near) return true;
        near = far;
    }
    return false;
}

bool ChainTest::keep(std::span<const int> group, ConstByteView labels, std::uint8_t label_mask,
                     ConstFloatView confidence) const {
    const int n = static_cast<int>(group.size());
    if (!enabled() || n < rule_.min_pixels) return false;
    const int w = confidence.width;
    if (n < kChainElongatedBelow * rule_.min_pixels) {
        int x0 = w, x1 = -1, y0 = confidence.height, y1 = -1;
        for (int i : group) {
            const int x = i % w, y = i / w;
            x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
        }
        if (static_cast<float>(std::max(x1 - x0, y1 - y0) + 1) < rule_.elongation * static_cast<float>(n)) return false;
    }
    // At most (1 - fraction) n pixels may lack the drop.
    const int allowed = n - static_cast<int>(std::ceil(rule_.fraction * static_cast<float>(n)));
    int missing = 0;
    for (int i : group) {
        const int x = i % w, y = i / w;
        if (drops(x, y, labels.at(x, y) & label_mask, confidence)) continue;
        if (++missing > allowed) return false;
    }
    return true;
}

void hysteresis(ByteView labels, FloatView strength, float low, float high, HysteresisScratch& scratch,
                const ChainTest* chains, ConstFloatView confidence) {
    const int w = labels.width, h = labels.height;
    auto& reached = scratch.reached;
    auto& stack = scratch.stack;
    reached.assign(static_cast<std::size_t>(w) * static_cast<std::size_t>(h), 0);
    stack.clear();
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
            if (labels.at(x, y) != 0 && strength.at(x, y) < low) labels.at(x, y) = 0;
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const int i = y * w + x;
            if (labels.at(x, y) == 0 || reached[i] || strength.at(x, y) < high) continue;
            reached[i] = 1;
            stack.push_back(i);
            while (!stack.empty()) {
                const int j = stack.back();
                stack.pop_back();
                const int jx = j % w, jy = j / w;
                for (int qy = std::max(jy - 1, 0); qy <= std::min(jy + 1, h - 1); ++qy) {
                    for (int qx = std::max(jx - 1, 0); qx <= std::min(jx + 1, w - 1); ++qx) {
                        const int k = qy * w + qx;
                        if (reached[k] || labels.at(qx, qy) == 0) continue;
                        reached[k] = 1;
                        stack.push_back(k);
                    }
                }
                // Across gaps along the edge (ChainRule::bridge_px).
                if (chains)
                    for (const ChainTest::Offset o : chains->bridge_offsets(labels.at(jx, jy))) {
                        const int qx = jx + o.dx, qy = jy + o.dy;
                        if (qx < 0 || qy < 0 || qx >= w || qy >= h) continue;
                        const int k = qy * w + qx;
                        if (reached[k] || labels.at(qx, qy) == 0 || !chains->bridges(o.dx, o.dy, labels.at(jx, jy), labels.at(qx, qy)))
                            continue;
                        reached[k] = 1;
                        stack.push_back(k);
                    }
            }
        }
    }
    if (chains && chains->enabled()) {
        // The groups no seed reached: the chain rule decides (reached 2: kept, 3: looked at).
        auto& group = scratch.group;
        for (int i0 = 0; i0 < w * h; ++i0) {
            if (reached[i0] || labels.at(i0 % w, i0 / w) == 0) continue;
            group.clear();
            group.push_back(i0);
            reached[i0] = 3;
            for (std::size_t g = 0; g < group.size(); ++g) {
                const int j = group[g], jx = j % w, jy = j / w;
                for (int qy = std::max(jy - 1, 0); qy <= std::min(jy + 1, h - 1); ++qy)
                    for (int qx = std::max(jx - 1, 0); qx <= std::min(jx + 1, w - 1); ++qx) {
                        const int k = qy * w + qx;
                        if (reached[k] || labels.at(qx, qy) == 0) continue;
                        reached[k] = 3;
                        group.push_back(k);
                    }
            }
            if (chains->keep(group, labels, 0xff, confidence))
                for (int j : group) reached[j] = 2;
        }
    }
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            if (reached[y * w + x] == 1 || reached[y * w + x] == 2) continue;
            labels.at(x, y) = 0;
            strength.at(x, y) = 0.0f;
        }
    }
}

} // namespace rfcam
