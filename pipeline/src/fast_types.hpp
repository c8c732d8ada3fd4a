// SPDX-License-Identifier: MIT
// Types shared by the fast extractor and its per-instruction-set row kernels.
#pragma once

#include "rfcam/pipeline/hsv.hpp"

#include <cstdint>
#include <vector>

namespace rfcam::fast {

inline constexpr int kMaxK = 64;
inline constexpr int kMaxAxes = 16;
/// Ring slots hold records of planes a fixed number of floats apart: a
/// multiple of 4 KiB plus 128 bytes, the smallest of these that fits the
/// width (frames up to 4096 wide; wider ones use a stride computed at run
/// time and the generic kernels).
inline constexpr int kPlaneStrides[3] = {1024 + 32, 2048 + 32, 4096 + 32};
constexpr int record_stride(int width) {
    for (int s : kPlaneStrides)
        if (width <= s - 32) return s;
    return 0;
}

/// One traversal direction, precomputed as the reference computes it.
struct DirSpec {
    float nx = 0, ny = 0;    // edge normal
    float hx = 0, hy = 0;    // unit vector of the shadow hue in M1 (M2: negated)
    float nhy = 0;           // -hy
    float label = 0;         // 1 + LED index
    // NMS samples at p + step (shadow side) and p - step (object side):
    // bilinear between (x0, y0) .. (x0 + 1, y0 + 1) with weights (fx, fy).
    int s_x0 = 0, s_y0 = 0, o_x0 = 0, o_y0 = 0;
    float s_fx = 0, s_fy = 0, o_fx = 0, o_fy = 0;
    int q_dx[kMaxK] = {}, q_dy[kMaxK] = {}; // color check pixels, i = 1..k
};

/// Two exactly opposite directions of the ring, pos < neg in ring order:
/// n_neg == -n_pos, so the projections of the gradient are exact negatives,
/// and each one's NMS samples are the other's. One projection serves both.
struct AxisSpec {
    int pos = 0, neg = 0; // indices into Config::dirs
    int kind = 0;         // 1: n_pos = (1, 0), 2: n_pos = (0, 1), 0: any
};

struct Config {
    bool two_shot = true;
    bool thin = true; // gradient_nms() on top of each direction's NMS
    float dark_floor = 1.0f; // hexagon_chroma()'s floor
    bool normalize = false;  // TwoShotParams::normalize
    bool noise_aware = false; // Method::TwoShot: light_chroma() instead of Equation 1
    NoiseAware na;            // its constants
    int k = 1;
    float low = 0, gate2 = 0; // gate2: below it no direction can reach low
    bool low_positive = true; // low > 0: m >= low implies m > 0
    float cos_tol = 0;
    float min_saturation = 0; // single-shot
    std::vector<DirSpec> dirs;
    std::vector<AxisSpec> axes; // every direction in one axis, or empty (then per direction)
    bool ring8 = false;         // the product's ring and two-shot check: ring8_row()
    bool aligned_hues = false;  // ring8 with hues 0, 90, 180, 270 on directions 0, 2, 4, 6
    float high = 0;             // candidates below it are weak (kWeakBit)
    int min_dx = 0, max_dx = 0; // column reach of the color check
};

/// Rows around the output row y. Hue-saturation rows are indexed by dy in
/// [-K, K] (null outside the image); gradient rows by dy in [-1, 1]. With a
/// record stride S (record_stride()), y1, x2, y2 are x1 + S, 2S, 3S and gy,
/// mag are gx + S, 2S.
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

/// Bits of a candidate's label during the fast path's hysteresis (labels are
/// at most kMaxLeds, so they stay clear of these). A label without them is a
/// kept candidate: strong (strength >= high), or weak and connected to one.
inline constexpr std::uint8_t kWeakBit = 0x40;  // weak, not settled yet
inline constexpr std::uint8_t kVisitBit = 0x80; // weak, in a group being flooded or left for the second step
inline constexpr int kMaxLeds = 63;

/// The weak edge candidates of one band (low <= strength < high; the strong
/// ones need no hysteresis) as flat pixel indices, the first `count` of
/// `index`. Kernels append with vector stores, so it holds kSlack entries
/// more than the band can produce; the extractor sizes it once per frame
/// size.
struct Candidates {
    static constexpr int kSlack = 64;
    std::vector<int> index;
    int count = 0;
    /// Per-row scratch of the kernels: x of the blocks that pass the gate and
    /// their lane bits.
    std::vector<int> block_x;
    std::vector<std::uint32_t> block_bits;

    void reset(std::size_t max_candidates, int width) {
        if (index.size() < max_candidates + kSlack) index.resize(max_candidates + kSlack);
        if (block_x.size() < static_cast<std::size_t>(width) + kSlack) {
            block_x.resize(static_cast<std::size_t>(width) + kSlack);
            block_bits.resize(static_cast<std::size_t>(width) + kSlack);
        }
        count = 0;
    }
    void push(int i) { index[static_cast<std::size_t>(count++)] = i; }
};

/// The kernels of one instruction set.
struct Kernels {
    const char* name;
    void (*hs)(const Config&, const std::uint8_t*, bool, const std::uint8_t*, bool, int, float*, float*, float*,
               float*, float*);
    /// Method::TwoShot's second step: `rows` are the raw records of the rows
    /// above, at and below (a, b and the 3 channel variances, `stride`
    /// floats apart), `vs` a scratch record of as many planes.
    void (*light)(const Config&, const float* const* rows, int, float*, int stride, float*, float*, float*, float*,
                  float*);
    void (*sobel)(const float*, const float*, const float*, int, float*, float*, float*);
    void (*directions)(const Config&, const RowSet&, int, int, std::uint8_t*, float*, Candidates&);
    void (*axes)(const Config&, const RowSet&, int, int, std::uint8_t*, float*, Candidates&);
    void (*ring8)(const Config&, const RowSet&, int, int, std::uint8_t*, float*, Candidates&);
    /// Copies a row of floats to memory that is not read back soon
    /// (non-temporal stores where there are such), and orders those stores
    /// before what the thread writes next.
    void (*stream_row)(float*, const float*, int);
    void (*stream_fence)();
};

const Kernels& scalar_kernels();
const Kernels* avx512_kernels(); // null when not built or the CPU lacks AVX-512 F/BW/DQ/VL/VBMI
const Kernels* avx2_kernels(); // null when not built or the CPU lacks AVX2
const Kernels* neon_kernels(); // null when not built
const Kernels* neon_simde_kernels(); // the NEON kernels through SIMDe on x86-64 (SSE4.1); null when not built

} // namespace rfcam::fast
