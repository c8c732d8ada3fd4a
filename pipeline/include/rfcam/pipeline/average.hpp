// SPDX-License-Identifier: MIT
// Pairs of a still scene averaged: K flash pairs (M1, M2) in, one pair out
// whose noise is 1/sqrt(K) of a single pair's.
//
// A one-pixel shadow hides one LED of eight, so its light's chroma is at
// about the noise of one pair (docs/pipeline.md, "Where it still loses"). On
// a still scene (a bin between two picks) K pairs hold the same light and
// K independent draws of the noise; their mean keeps the shadow and divides
// the noise variance by K. NoiseCurve::averaged(K) is the mean's curve.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/noise.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace rfcam {

class PairAverage {
public:
    /// Sums are 16-bit: 257 frames of 255 would overflow.
    static constexpr int kMaxPairs = 256;

    /// Adds one pair (any channel order). Empty on success; otherwise what
    /// is wrong (the sizes differ from the first pair's, or kMaxPairs are
    /// already in), and nothing is added.
    std::string add(ColorView m1, ColorView m2);
    [[nodiscard]] int count() const { return count_; }
    [[nodiscard]] int width() const { return width_; }
    [[nodiscard]] int height() const { return height_; }
    /// The rounded means of the pairs added, RGB (`m1`, `m2` resized when
    /// their size differs). Nothing to write before the first add().
    void mean(ColorImage& m1, ColorImage& m2) const;
    /// Forgets the pairs (the buffers are kept for the next K).
    void reset() { count_ = 0; }

    /// Whether the scene moved: the share of M1's pixels, on a grid of
    /// every 4th row and column, where a channel leaves the mean so far by
    /// more than kMovedSigmas times its noise (`frame_noise`: one frame's
    /// curve, at the mean's level; the mean's own noise included). Noise
    /// alone puts almost none there; a moved part, a hand or a changed
    /// light puts its whole area. True when the share exceeds
    /// kMovedFraction; false before the first add() or for another size.
    /// `share` (optional) receives it.
    [[nodiscard]] bool moved(ColorView m1, const NoiseCurve& frame_noise, double* share = nullptr) const;
    static constexpr float kMovedSigmas = 5.0f;
    static constexpr double kMovedFraction = 0.01;

private:
    int width_ = 0, height_ = 0, count_ = 0;
    std::vector<std::uint16_t> sum1_, sum2_;
};

} // namespace rfcam
