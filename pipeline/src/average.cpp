// SPDX-License-Identifier: MIT
#include "rfcam/pipeline/average.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>

namespace rfcam {

namespace {

void accumulate(ColorView v, std::vector<std::uint16_t>& sum, bool first) {
    const int w = v.width;
    std::uint16_t* s = sum.data();
    const int r = v.order == ChannelOrder::RGB ? 0 : 2, b = 2 - r;
    for (int y = 0; y < v.height; ++y) {
        const std::uint8_t* p = v.row(y);
        std::uint16_t* o = s + static_cast<std::size_t>(y) * w * 3;
        if (first)
            for (int x = 0; x < w; ++x)
                o[3 * x] = p[3 * x + r], o[3 * x + 1] = p[3 * x + 1], o[3 * x + 2] = p[3 * x + b];
        else
            for (int x = 0; x < w; ++x)
                o[3 * x] = static_cast<std::uint16_t>(o[3 * x] + p[3 * x + r]),
                o[3 * x + 1] = static_cast<std::uint16_t>(o[3 * x + 1] + p[3 * x + 1]),
                o[3 * x + 2] = static_cast<std::uint16_t>(o[3 * x + 2] + p[3 * x + b]);
    }
}

void divide(const std::vector<std::uint16_t>& sum, int k, ColorImage& out) {
    // Rounded to nearest: (s + k / 2) / k, in integers (the same on every machine).
    const unsigned half = static_cast<unsigned>(k) / 2, kk = static_cast<unsigned>(k);
    for (std::size_t i = 0; i < sum.size(); ++i) out.pixels[i] = static_cast<std::uint8_t>((sum[i] + half) / kk);
}

} // namespace

std::string PairAverage::add(ColorView m1, ColorView m2) {
    if (m1.empty() || m2.empty()) return "pair average: an empty frame";
    if (m1.width != m2.width || m1.height != m2.height)
        return "pair average: M1 is " + std::to_string(m1.width) + "x" + std::to_string(m1.height) + ", M2 " +
               std::to_string(m2.width) + "x" + std::to_string(m2.height);
    if (count_ > 0 && (m1.width != width_ || m1.height != height_))
        return "pair average: a " + std::to_string(m1.width) + "x" + std::to_string(m1.height) + " pair after " +
               std::to_string(width_) + "x" + std::to_string(height_) + " ones";
    if (count_ >= kMaxPairs) return "pair average: already " + std::to_string(kMaxPairs) + " pairs";
    if (count_ == 0) {
        width_ = m1.width, height_ = m1.height;
        const std::size_t n = static_cast<std::size_t>(width_) * height_ * 3;
        sum1_.resize(n), sum2_.resize(n);
    }
    accumulate(m1, sum1_, count_ == 0);
    accumulate(m2, sum2_, count_ == 0);
    ++count_;
    return {};
}

void PairAverage::mean(ColorImage& m1, ColorImage& m2) const {
    if (count_ == 0) return;
    for (ColorImage* o : {&m1, &m2})
        if (o->width != width_ || o->height != height_ || o->pixels.size() != sum1_.size()) *o = ColorImage(width_, height_);
    divide(sum1_, count_, m1);
    divide(sum2_, count_, m2);
}

bool PairAverage::moved(ColorView m1, const NoiseCurve& frame_noise, double* share) const {
    if (share) *share = 0.0;
    if (count_ == 0 || m1.empty() || m1.width != width_ || m1.height != height_ || frame_noise.empty()) return false;
    const float k = static_cast<float>(count_);
    const float spread = kMovedSigmas * std::sqrt(1.0f + 1.0f / k); // the new frame's noise and the mean's
    // Per channel and code, the threshold on |new - mean| (a table: the curve interpolated once).
    float limit[3][256];
    for (int c = 0; c < 3; ++c)
        for (int v = 0; v < 256; ++v) limit[c][v] = spread * frame_noise.sigma_at(c, static_cast<float>(v));
    const int r = m1.order == ChannelOrder::RGB ? 0 : 2, b = 2 - r;
    std::size_t n = 0, off = 0;
    for (int y = 0; y < height_; y += 4) {
        const std::uint8_t* p = m1.row(y);
        const std::uint16_t* s = sum1_.data() + static_cast<std::size_t>(y) * width_ * 3;
        for (int x = 0; x < width_; x += 4, ++n) {
            const int src[3] = {p[3 * x + r], p[3 * x + 1], p[3 * x + b]};
            for (int c = 0; c < 3; ++c) {
                const float mean = static_cast<float>(s[3 * x + c]) / k;
                const int level = std::clamp(static_cast<int>(mean + 0.5f), 0, 255);
                if (std::abs(static_cast<float>(src[c]) - mean) > limit[c][level]) {
                    ++off;
                    break;
                }
            }
        }
    }
    const double f = n ? static_cast<double>(off) / static_cast<double>(n) : 0.0;
    if (share) *share = f;
    return f > kMovedFraction;
}

} // namespace rfcam
