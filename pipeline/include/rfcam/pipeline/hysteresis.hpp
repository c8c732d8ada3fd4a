// SPDX-License-Identifier: MIT
// Connected components and hysteresis thresholding of edge candidates (Canny-like).
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/params.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <cstdint>
#include <span>
#include <vector>

namespace rfcam {

/// Buffers of the flood fill, kept between frames so steady state allocates nothing.
struct HysteresisScratch {
    std::vector<int> stack;
    std::vector<int> group; // ChainTest: the group being looked at
    std::vector<std::uint8_t> reached;
};

/// ChainRule (params.hpp) on one group of candidates: whether a group that
/// holds no pixel >= high is kept all the same, as the edge of a narrow
/// shadow. Shared by the reference and the fast path, so both decide alike.
class ChainTest {
public:
    /// `steps[i]`: the traversal step (traversal_step(normal)) of label i + 1.
    ChainTest(const ChainRule& rule, std::span<const Vec2> steps);

    [[nodiscard]] bool enabled() const { return rule_.min_pixels > 0; }
    [[nodiscard]] int min_pixels() const { return rule_.min_pixels; }
    /// How far a seed reaches across a gap (ChainRule::bridge_px; 0 when the rule is off).
    [[nodiscard]] int bridge_px() const { return bridge_; }
    struct Offset {
        int dx, dy;
    };
    /// The offsets bridges() may accept from a pixel of label `la` (its own
    /// tangent test passed), for the floods to try; empty for other labels.
    [[nodiscard]] std::span<const Offset> bridge_offsets(int la) const {
        if (la < 1 || la > static_cast<int>(bridge_offsets_.size())) return {};
        return bridge_offsets_[static_cast<std::size_t>(la - 1)];
    }
    /// Whether a candidate of label `lb` at offset (dx, dy) from one of label
    /// `la` belongs to its group across a gap (ChainRule: along both
    /// pixels' tangents, of like directions). Symmetric; |dx|, |dy| <=
    /// bridge_px() and max(|dx|, |dy|) >= 2, labels 1..N.
    [[nodiscard]] bool bridges(int dx, int dy, int la, int lb) const {
        const int r = bridge_, side = 2 * r + 1, n = static_cast<int>(steps_.size());
        if (la < 1 || lb < 1 || la > n || lb > n) return false;
        return bridge_table_[((static_cast<std::size_t>(la - 1) * n + (lb - 1)) * side + (dy + r)) * side + (dx + r)] != 0;
    }

    /// `group`: pixel indices (y * width + x) of one 8-connected group;
    /// `labels`: the label plane, of which `label_mask` holds the label
    /// (other bits are the caller's marks); `confidence`: the whole frame's,
    /// of the same size.
    [[nodiscard]] bool keep(std::span<const int> group, ConstByteView labels, std::uint8_t label_mask,
                            ConstFloatView confidence) const;

private:
    /// Whether the confidence drops on the shadow side of pixel (x, y) of
    /// label `label`: conf(p + (j + 1) s) < drop conf(p + j s) for some j in
    /// 1..reach (steps rounded to pixels as step_pixel() does; none outside
    /// the frame).
    [[nodiscard]] bool drops(int x, int y, int label, ConstFloatView confidence) const;

    ChainRule rule_;
    std::vector<Vec2> steps_;
    int bridge_ = 0;
    std::vector<std::uint8_t> bridge_table_; // [la - 1][lb - 1][dy + r][dx + r]
    std::vector<std::vector<Offset>> bridge_offsets_; // [la - 1]
};

/// Keeps the 8-connected components of candidate pixels (label != 0) that
/// contain at least one pixel with strength >= high, and, with `chains`,
/// the others that its rule keeps (read on `confidence`); candidates below
/// `low` are dropped first. Dropped pixels get label 0 and strength 0.
void hysteresis(ByteView labels, FloatView strength, float low, float high, HysteresisScratch& scratch,
                const ChainTest* chains = nullptr, ConstFloatView confidence = {});

} // namespace rfcam
