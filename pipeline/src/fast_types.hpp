// SPDX-License-Identifier: MIT
// Types shared by the fast extractor and its per-instruction-set row kernels.
#pragma once

#include <cstdint>
#include <vector>

namespace rfcam::fast {

inline constexpr int kMaxK = 64;

/// One traversal direction, precomputed as the reference computes it.
struct DirSpec {
    float nx = 0, ny = 0;    // edge normal
    float hx = 0, hy = 0;    // unit vector of the shadow hue in M1 (M2: negated)
    float label = 0;         // 1 + LED index
    // NMS samples at p + step (shadow side) and p - step (object side):
    // bilinear between (x0, y0) .. (x0 + 1, y0 + 1) with weights (fx, fy).
    int s_x0 = 0, s_y0 = 0, o_x0 = 0, o_y0 = 0;
    float s_fx = 0, s_fy = 0, o_fx = 0, o_fy = 0;
    int q_dx[kMaxK] = {}, q_dy[kMaxK] = {}; // color check pixels, i = 1..k
};

struct Config {
    bool two_shot = true;
    bool thin = true; // gradient_nms() on top of each direction's NMS
    float dark_floor = 1.0f; // hexagon_chroma()'s floor
    bool normalize = false;  // TwoShotParams::normalize
    int k = 1;
    float low = 0, gate2 = 0; // gate2: below it no direction can reach low
    float cos_tol = 0;
    float min_saturation = 0; // single-shot
    std::vector<DirSpec> dirs;
    int min_dx = 0, max_dx = 0; // column reach of the color check
};

/// Rows around the output row y. Hue-saturation rows are indexed by dy in
/// [-K, K] (null outside the image); gradient rows by dy in [-1, 1].
struct RowSet {
    static constexpr int kSpan = 2 * kMaxK + 1;
    const float* x1[kSpan] = {};
    const float* y1[kSpan] = {};
    const float* x2[kSpan] = {};
    const float* y2[kSpan] = {};
    const float* conf[kSpan] = {}; // single-shot: the saturation |(x1, y1)|
    const float* gx[3] = {};
    const float* gy[3] = {};
    const float* mag[3] = {}; // gx^2 + gy^2
    int k_half = 0; // K: index of dy = 0 is K
};

/// Edge candidates of one band, as flat pixel indices.
struct Candidates {
    std::vector<int> index;
};

/// The kernels of one instruction set.
struct Kernels {
    const char* name;
    void (*hs)(const std::uint8_t*, bool, const std::uint8_t*, bool, int, bool, bool, float, float*, float*, float*,
               float*, float*);
    void (*sobel)(const float*, const float*, const float*, int, float*, float*, float*);
    void (*directions)(const Config&, const RowSet&, int, int, std::uint8_t*, float*, Candidates&);
};

const Kernels& scalar_kernels();
const Kernels* avx2_kernels(); // null when not built or the CPU lacks AVX2
const Kernels* neon_kernels(); // null when not built

} // namespace rfcam::fast
