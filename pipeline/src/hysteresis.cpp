// SPDX-License-Identifier: MIT
// Hysteresis by flood fill from strong candidates through 8-connected weak ones.
#include "rfcam/pipeline/hysteresis.hpp"

#include <algorithm>

namespace rfcam {

void hysteresis(ByteView labels, FloatView strength, float low, float high, HysteresisScratch& scratch) {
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
            }
        }
    }
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            if (reached[y * w + x]) continue;
            labels.at(x, y) = 0;
            strength.at(x, y) = 0.0f;
        }
    }
}

} // namespace rfcam
