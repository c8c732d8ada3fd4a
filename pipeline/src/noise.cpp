// SPDX-License-Identifier: MIT
// Noise curves (photon transfer in output code values) and their quadratic fit.
#include "rfcam/pipeline/noise.hpp"

#include "rfcam/pipeline/hsv.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>

namespace rfcam {

bool PoolingRatios::independent() const {
    return *this == PoolingRatios{};
}

PoolingRatios PoolingRatios::snapped() const {
    for (const std::array<float, 3>* r : fields())
        for (const float v : *r)
            if (!(std::abs(v - 1.0f) <= kIndependent)) return *this;
    return PoolingRatios{};
}

const char* PoolingRatios::invalid_key() const {
    const auto all = fields();
    for (int k = 0; k < 3; ++k)
        for (const float r : *all[static_cast<std::size_t>(k)])
            if (!std::isfinite(r) || r < kMin || r > kMax) return kKeys[k];
    return nullptr;
}

std::string PoolingRatios::validate() const {
    const char* key = invalid_key();
    if (!key) return {};
    char buf[160];
    std::snprintf(buf, sizeof buf, "noise curve: the %s must be 3 numbers (R, G, B) in [%g, %g]", key,
                  static_cast<double>(kMin), static_cast<double>(kMax));
    return buf;
}

std::string NoiseCurve::validate() const {
    if (level.empty()) return "noise curve has no levels";
    for (const auto& s : sigma)
        if (s.size() != level.size())
            return "noise curve: " + std::to_string(level.size()) + " levels but " + std::to_string(s.size()) +
                   " sigmas in a channel";
    for (std::size_t i = 0; i < level.size(); ++i) {
        if (!std::isfinite(level[i]) || level[i] < 0.0f || level[i] > 255.0f)
            return "noise curve: level " + std::to_string(level[i]) + " is outside 0..255";
        if (i > 0 && !(level[i] > level[i - 1])) return "noise curve: levels must strictly increase";
        for (int c = 0; c < 3; ++c) {
            const float s = sigma[static_cast<std::size_t>(c)][i];
            if (!std::isfinite(s) || s <= 0.0f || s > 128.0f)
                return "noise curve: sigma " + std::to_string(s) + " must be in (0, 128] code values";
        }
    }
    if (!std::isfinite(analog_gain) || analog_gain <= 0.0) return "noise curve: analog_gain must be > 0";
    return pooling.validate();
}

float NoiseCurve::sigma_at(int channel, float v) const {
    const auto& s = sigma[static_cast<std::size_t>(channel)];
    if (level.empty()) return 1.0f;
    if (v <= level.front()) return s.front();
    if (v >= level.back()) return s.back();
    const auto it = std::upper_bound(level.begin(), level.end(), v);
    const std::size_t i = static_cast<std::size_t>(it - level.begin());
    const float t = (v - level[i - 1]) / (level[i] - level[i - 1]);
    return s[i - 1] + t * (s[i] - s[i - 1]);
}

NoiseCurve NoiseCurve::averaged(int frames) const {
    if (frames <= 1 || empty()) return *this;
    constexpr float kRounding = 1.0f / 12.0f; // the mean's rounding to a code, uniform within +-0.5
    const float k = static_cast<float>(frames);
    NoiseCurve out = *this;
    for (std::size_t c = 0; c < 3; ++c) {
        double mean_var = 0.0;
        for (float& s : out.sigma[c]) {
            mean_var += static_cast<double>(s) * s;
            s = std::sqrt(s * s / k + kRounding);
        }
        const float v = static_cast<float>(mean_var / static_cast<double>(level.size())) / k;
        for (std::array<float, 3>* f : out.pooling.fields()) {
            float& r = (*f)[c];
            r = std::clamp((r * v + kRounding) / (v + kRounding), PoolingRatios::kMin, PoolingRatios::kMax);
        }
    }
    out.pooling = out.pooling.snapped();
    return out;
}

NoiseCurve NoiseCurve::default_sensor() {
    // Sampled from the virtual rig's default SensorModel at gain 1 (the test
    // tests/rig/test_noise_curve.cpp keeps the two equal); channels alike.
    static const float kLevel[] = {2, 8, 16, 32, 64, 96, 128, 160, 192, 224, 250};
    static const float kSigma[] = {1.52f, 2.07f, 1.99f, 1.70f, 1.48f, 1.38f, 1.31f, 1.26f, 1.22f, 1.19f, 1.16f};
    NoiseCurve c;
    c.level.assign(std::begin(kLevel), std::end(kLevel));
    for (auto& s : c.sigma) s.assign(std::begin(kSigma), std::end(kSigma));
    return c;
}

namespace {

/// Solves the 3x3 system A x = b (Gaussian elimination with partial pivoting).
/// Returns false when A is singular.
bool solve3(double a[3][3], double b[3], double x[3]) {
    for (int col = 0; col < 3; ++col) {
        int piv = col;
        for (int r = col + 1; r < 3; ++r)
            if (std::abs(a[r][col]) > std::abs(a[piv][col])) piv = r;
        if (std::abs(a[piv][col]) < 1e-300) return false;
        if (piv != col) {
            for (int k = 0; k < 3; ++k) std::swap(a[col][k], a[piv][k]);
            std::swap(b[col], b[piv]);
        }
        for (int r = col + 1; r < 3; ++r) {
            const double f = a[r][col] / a[col][col];
            for (int k = col; k < 3; ++k) a[r][k] -= f * a[col][k];
            b[r] -= f * b[col];
        }
    }
    for (int r = 2; r >= 0; --r) {
        double s = b[r];
        for (int k = r + 1; k < 3; ++k) s -= a[r][k] * x[k];
        x[r] = s / a[r][r];
    }
    return true;
}

} // namespace

NoiseModel NoiseModel::fit(const NoiseCurve& curve) {
    NoiseModel m;
    if (!curve.validate().empty()) return m;
    m.pooling = curve.pooling;
    const std::size_t n = curve.level.size();
    const int terms = n >= 3 ? 3 : static_cast<int>(n);
    for (int c = 0; c < 3; ++c) {
        const auto& s = curve.sigma[static_cast<std::size_t>(c)];
        // Weighted least squares on var = sum_k p_k v^k, weights 1 / var^2.
        // Levels scaled by 1/255 for conditioning.
        double a[3][3] = {}, b[3] = {}, p[3] = {};
        for (std::size_t i = 0; i < n; ++i) {
            const double v = curve.level[i] / 255.0, var = static_cast<double>(s[i]) * s[i];
            const double wt = 1.0 / (var * var);
            const double basis[3] = {1.0, v, v * v};
            for (int r = 0; r < terms; ++r) {
                b[r] += wt * basis[r] * var;
                for (int k = 0; k < terms; ++k) a[r][k] += wt * basis[r] * basis[k];
            }
        }
        for (int r = terms; r < 3; ++r) a[r][r] = 1.0; // unused terms pinned to 0
        if (!solve3(a, b, p)) {
            p[0] = static_cast<double>(s[0]) * s[0], p[1] = p[2] = 0.0;
        }
        const std::size_t ci = static_cast<std::size_t>(c);
        m.c0[ci] = static_cast<float>(p[0]);
        m.c1[ci] = static_cast<float>(p[1] / 255.0);
        m.c2[ci] = static_cast<float>(p[2] / (255.0 * 255.0));
    }
    return m;
}

float NoiseModel::variance(int channel, float v) const {
    const std::size_t c = static_cast<std::size_t>(channel);
    return std::max(floor, c0[c] + v * (c1[c] + v * c2[c]));
}

double NoiseModel::max_relative_error(const NoiseCurve& curve) const {
    double worst = 0.0;
    for (int c = 0; c < 3; ++c)
        for (std::size_t i = 0; i < curve.level.size(); ++i) {
            const double s = curve.sigma[static_cast<std::size_t>(c)][i];
            worst = std::max(worst, std::abs(std::sqrt(variance(c, curve.level[i])) / s - 1.0));
        }
    return worst;
}

namespace {

/// The median of a histogram of `total` values in steps of 1/64 (interpolated within its step).
double histogram_median(const std::uint32_t* h, int steps, std::uint32_t total) {
    const double half = total / 2.0;
    double below = 0.0;
    for (int k = 0; k < steps; ++k) {
        if (below + h[k] >= half) return (k + (half - below) / std::max<std::uint32_t>(h[k], 1u)) / 64.0;
        below += h[k];
    }
    return steps / 64.0;
}

} // namespace

NoiseCurve estimate_noise_curve(const ColorView& m1, const ColorView& m2, std::string& why,
                                const NoiseEstimateOptions& o) {
    why.clear();
    NoiseCurve curve;
    if (m1.empty() || m2.empty() || m1.width != m2.width || m1.height != m2.height) {
        why = "the noise estimate needs two frames of one size";
        return curve;
    }
    constexpr int kLag = 5, kBlock = 8;
    const double local_ratio = std::max(1.0, o.local_ratio);
    if (m1.width < 2 * kLag + 3 || m1.height < 2 * kLag + 3) {
        why = "the noise estimate needs frames of at least 13x13 pixels";
        return curve;
    }
    const int w = m1.width, h = m1.height;
    const int bin_codes = std::clamp(o.bin_codes, 1, 128);
    const int bins = (255 + bin_codes) / bin_codes;
    // |b| histogram per channel and level bin, in steps of 1/64 code up to 32 codes (larger ones in the last step).
    constexpr int kSteps = 32 * 64;
    std::vector<std::uint32_t> hist(static_cast<std::size_t>(3 * bins * kSteps), 0u);
    std::vector<double> level_sum(static_cast<std::size_t>(3 * bins), 0.0);
    std::vector<std::uint32_t> count(static_cast<std::size_t>(3 * bins), 0u);
    // A cell (channel, level bin) with `need` windows has a sigma: the median of |b| (interpolated within
    // its histogram step) over the Gaussian's 0.6745.
    const std::uint32_t need = static_cast<std::uint32_t>(std::max(1, o.min_samples));
    auto cell_sigma = [&](std::size_t cell) { return histogram_median(&hist[cell * kSteps], kSteps, count[cell]) / 0.6744898; };
    // The PoolingRatios: per channel, |b| along rows of the broad pooling and of the other estimates (the
    // sharp pooling, the lines along rows and columns, the diagonal ones), each over its own gain for
    // independent pixels, on one set of windows; a ratio is the square of two medians' ratio.
    enum { kBroad, kSharp, kLine, kDiagonal, kEstimates };
    std::vector<std::uint32_t> ratio_hist(static_cast<std::size_t>(3 * kEstimates * kSteps), 0u);
    std::array<std::uint32_t, 3> ratio_count{};
    // The other estimates' weights over the 3x3 window (row-major; kLightEstimateWeights, the poolings as
    // means and the lines as sums, as light_sharper() takes them), the histogram each goes to, and the norm
    // 1 / sqrt(1.5 sum w^2) of each histogram's b.
    constexpr int kOthers = kLightEstimates - 1;
    static constexpr int kHistOf[kOthers] = {kSharp, kLine, kLine, kDiagonal, kDiagonal};
    float est_w[kOthers][9] = {};
    double est_norm[kEstimates] = {};
    {
        double w2[kEstimates] = {};
        for (int e = 0; e < kLightEstimates; ++e) {
            const bool pooling = e == kBroadPooling || e == kSharpPooling;
            int sum = 0;
            for (const auto& row : kLightEstimateWeights[e])
                for (int v : row) sum += v;
            double e_w2 = 0.0;
            for (int k = 0; k < 9; ++k) {
                const float wk = pooling ? static_cast<float>(kLightEstimateWeights[e][k / 3][k % 3]) / static_cast<float>(sum)
                                         : static_cast<float>(kLightEstimateWeights[e][k / 3][k % 3]);
                if (e > 0) est_w[e - 1][k] = wk;
                e_w2 += static_cast<double>(wk) * wk;
            }
            w2[e == 0 ? kBroad : kHistOf[e - 1]] = e_w2;
        }
        for (int e = 0; e < kEstimates; ++e) est_norm[e] = 1.0 / std::sqrt(1.5 * w2[e]);
    }
    // One row of the other estimates (two orientations each for the lines).
    std::vector<float> est_row(static_cast<std::size_t>(kOthers * m1.width));
    const double max_ratio = std::max(1.0, o.max_ratio);
    const int ca[3] = {m1.order == ChannelOrder::BGR ? 2 : 0, 1, m1.order == ChannelOrder::BGR ? 0 : 2};
    const int cb[3] = {m2.order == ChannelOrder::BGR ? 2 : 0, 1, m2.order == ChannelOrder::BGR ? 0 : 2};
    float pool_w[9];
    for (int k = 0; k < 9; ++k)
        pool_w[k] = static_cast<float>(kPoolTaps[k / 3] * kPoolTaps[k % 3]) / static_cast<float>(kPoolSum);
    const float nan = std::numeric_limits<float>::quiet_NaN();
    const int bw = (w + kBlock - 1) / kBlock, bh = (h + kBlock - 1) / kBlock;
    std::vector<double> bs1(static_cast<std::size_t>(bw * bh)), bs2(bs1.size());
    std::vector<float> ratio(bs1.size()), pooled(static_cast<std::size_t>(w) * h);
    std::vector<std::uint8_t> level_at(pooled.size());
    for (int c = 0; c < 3; ++c) {
        // The light's ratio M1 / M2 per 8x8 block (unclipped pixels), bilinear between block centres: smooth
        // like the illumination, and with negligible noise of its own.
        std::fill(bs1.begin(), bs1.end(), 0.0);
        std::fill(bs2.begin(), bs2.end(), 0.0);
        for (int y = 0; y < h; ++y) {
            const std::uint8_t* a = m1.row(y);
            const std::uint8_t* b = m2.row(y);
            for (int x = 0; x < w; ++x) {
                const int va = a[3 * x + ca[c]], vb = b[3 * x + cb[c]];
                if (va == 0 || va == 255 || vb == 0 || vb == 255) continue;
                const std::size_t k = static_cast<std::size_t>((y / kBlock) * bw + x / kBlock);
                bs1[k] += va, bs2[k] += vb;
            }
        }
        for (std::size_t k = 0; k < ratio.size(); ++k) ratio[k] = bs2[k] > 0.0 ? static_cast<float>(bs1[k] / bs2[k]) : nan;
        auto ratio_at = [&](int x, int y) {
            const float fx = std::clamp((static_cast<float>(x) + 0.5f) / kBlock - 0.5f, 0.0f, static_cast<float>(bw - 1));
            const float fy = std::clamp((static_cast<float>(y) + 0.5f) / kBlock - 0.5f, 0.0f, static_cast<float>(bh - 1));
            const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
            const int x1 = std::min(x0 + 1, bw - 1), y1 = std::min(y0 + 1, bh - 1);
            const float tx = fx - static_cast<float>(x0), ty = fy - static_cast<float>(y0);
            auto r = [&](int bx, int by) { return ratio[static_cast<std::size_t>(by * bw + bx)]; };
            return (1 - ty) * ((1 - tx) * r(x0, y0) + tx * r(x1, y0)) + ty * ((1 - tx) * r(x0, y1) + tx * r(x1, y1));
        };
        // e = M1 - alpha M2 pooled (1 2 1) x (1 2 1) / 16, over sqrt(1 + alpha^2): texture and surface colour
        // cancel, and its spread is the pooling's gain times sigma. NaN where a code is clipped, where alpha
        // leaves [1 / max_ratio, max_ratio], or where the window's own ratio leaves alpha by more than
        // local_ratio (a shadow, a colour step, a highlight of one LED's hue).
        std::fill(pooled.begin(), pooled.end(), nan);
        for (int y = 1; y + 1 < h; ++y) {
            const std::uint8_t* a[3] = {m1.row(y - 1), m1.row(y), m1.row(y + 1)};
            const std::uint8_t* b[3] = {m2.row(y - 1), m2.row(y), m2.row(y + 1)};
            for (int x = 1; x + 1 < w; ++x) {
                const float alpha = ratio_at(x, y);
                int sa = 0, sb = 0, lo = 255, hi = 0;
                float e = 0.0f;
                for (int dy = 0, k = 0; dy < 3; ++dy)
                    for (int dx = -1; dx <= 1; ++dx, ++k) {
                        const int va = a[dy][3 * (x + dx) + ca[c]], vb = b[dy][3 * (x + dx) + cb[c]];
                        sa += va, sb += vb;
                        lo = std::min({lo, va, vb}), hi = std::max({hi, va, vb});
                        e += pool_w[k] * (static_cast<float>(va) - alpha * static_cast<float>(vb));
                    }
                const std::size_t p = static_cast<std::size_t>(y) * w + x;
                level_at[p] = static_cast<std::uint8_t>((sa + sb + 9) / 18);
                if (lo <= 0 || hi >= 255 || !(alpha > 0.0f)) continue; // clipped: its noise is not the sensor's
                const double local = static_cast<double>(sa) / sb / alpha;
                if (alpha > max_ratio || alpha * max_ratio < 1.0 || local > local_ratio || local * local_ratio < 1.0)
                    continue;
                pooled[p] = e / std::sqrt(1.0f + alpha * alpha);
            }
        }
        // b = P(x) - (P(x - 5) + P(x + 5)) / 2 along rows and columns: zero on a ramp, and for the pooled values
        // 5 px apart independent (their windows share no pixel, nor a demosaic's neighbours), 1.5 times P's
        // variance.
        const double norm = 1.0 / std::sqrt(1.5 * kPoolGain2);
        for (int y = kLag + 1; y + kLag + 1 < h; ++y)
            for (int x = kLag + 1; x + kLag + 1 < w; ++x) {
                const std::size_t p = static_cast<std::size_t>(y) * w + x;
                const float v = pooled[p];
                if (std::isnan(v)) continue;
                const int bin = std::min(bins - 1, level_at[p] / bin_codes);
                const std::size_t cell = static_cast<std::size_t>(c * bins + bin);
                for (const std::size_t off : {std::size_t{kLag}, static_cast<std::size_t>(kLag) * w}) {
                    const float u = pooled[p - off], d = pooled[p + off];
                    if (std::isnan(u) || std::isnan(d)) continue;
                    const double r = std::abs(v - 0.5 * (u + d)) * norm;
                    const int step = std::min(kSteps - 1, static_cast<int>(r * 64.0));
                    ++hist[cell * kSteps + static_cast<std::size_t>(step)];
                    level_sum[cell] += level_at[p];
                    ++count[cell];
                }
            }
        // The PoolingRatios' statistic, a second pass: where the window is flat, b along rows of the broad
        // pooling and of the other estimates. Flat: the spread of s = M1 + M2 over the window no more than
        // the noise gives it (8 var(s), var(s) = 2 sigma^2 at the bin's sigma), so that little of the
        // texture the ratio alpha leaves in e (which would weigh more in the broad pooling than in the
        // others, as a correlation between pixels) remains. s's noise is uncorrelated with e's (M1 + M2
        // and M1 - alpha M2 for alpha near 1), so the selection does not bias e's statistics.
        std::vector<double> bin_sigma(static_cast<std::size_t>(bins), 0.0);
        for (int bin = 0; bin < bins; ++bin) {
            const std::size_t cell = static_cast<std::size_t>(c * bins + bin);
            if (count[cell] >= need) bin_sigma[static_cast<std::size_t>(bin)] = cell_sigma(cell);
        }
        std::uint32_t* rh = &ratio_hist[static_cast<std::size_t>(c * kEstimates * kSteps)];
        auto add = [&](int e, double r) {
            ++rh[static_cast<std::size_t>(e * kSteps + std::min(kSteps - 1, static_cast<int>(r * est_norm[e] * 64.0)))];
        };
        std::vector<char> flat(static_cast<std::size_t>(w));
        for (int y = 1; y + 1 < h; ++y) {
            const std::uint8_t* a[3] = {m1.row(y - 1), m1.row(y), m1.row(y + 1)};
            const std::uint8_t* b[3] = {m2.row(y - 1), m2.row(y), m2.row(y + 1)};
            const float* pr = &pooled[static_cast<std::size_t>(y) * w];
            std::fill(flat.begin(), flat.end(), 0);
            for (int x = 1; x + 1 < w; ++x) {
                if (std::isnan(pr[x])) continue;
                const std::size_t p = static_cast<std::size_t>(y) * w + x;
                const double sig = bin_sigma[static_cast<std::size_t>(std::min(bins - 1, level_at[p] / bin_codes))];
                if (!(sig > 0.0)) continue;
                const float alpha = ratio_at(x, y);
                float ek[9], sk[9], smean = 0.0f;
                for (int dy = 0, k = 0; dy < 3; ++dy)
                    for (int dx = -1; dx <= 1; ++dx, ++k) {
                        const int va = a[dy][3 * (x + dx) + ca[c]], vb = b[dy][3 * (x + dx) + cb[c]];
                        ek[k] = static_cast<float>(va) - alpha * static_cast<float>(vb);
                        sk[k] = static_cast<float>(va + vb);
                        smean += sk[k];
                    }
                smean /= 9.0f;
                double spread = 0.0;
                for (float v : sk) spread += (v - smean) * (v - smean);
                if (spread > 16.0 * sig * sig) continue;
                flat[static_cast<std::size_t>(x)] = 1;
                const float unit = 1.0f / std::sqrt(1.0f + alpha * alpha);
                for (int e = 0; e < kOthers; ++e) {
                    float sum = 0.0f;
                    for (int k = 0; k < 9; ++k) sum += est_w[e][k] * ek[k];
                    est_row[static_cast<std::size_t>(e * w + x)] = sum * unit;
                }
            }
            for (int x = kLag + 1; x + kLag + 1 < w; ++x) {
                if (!flat[static_cast<std::size_t>(x)] || !flat[static_cast<std::size_t>(x - kLag)] ||
                    !flat[static_cast<std::size_t>(x + kLag)])
                    continue;
                add(kBroad, std::abs(pr[x] - 0.5 * (pr[x - kLag] + pr[x + kLag])));
                auto bk = [&](int k) {
                    const float* q = &est_row[static_cast<std::size_t>(k * w)];
                    return std::abs(q[x] - 0.5 * (q[x - kLag] + q[x + kLag]));
                };
                for (int e = 0; e < kOthers; ++e) add(kHistOf[e], bk(e));
                ++ratio_count[static_cast<std::size_t>(c)];
            }
        }
    }
    // Per channel, sigma at each level bin with enough windows (cell_sigma()).
    std::array<std::vector<double>, 3> lv, sg;
    std::vector<char> used(static_cast<std::size_t>(bins), 0);
    std::vector<double> bin_level(static_cast<std::size_t>(bins), 0.0), bin_weight(static_cast<std::size_t>(bins), 0.0);
    for (int c = 0; c < 3; ++c)
        for (int bin = 0; bin < bins; ++bin) {
            const std::size_t cell = static_cast<std::size_t>(c * bins + bin);
            if (count[cell] < need) continue;
            const double level = level_sum[cell] / count[cell];
            lv[static_cast<std::size_t>(c)].push_back(level);
            sg[static_cast<std::size_t>(c)].push_back(std::clamp(cell_sigma(cell), 0.05, 128.0));
            used[static_cast<std::size_t>(bin)] = 1;
            bin_level[static_cast<std::size_t>(bin)] += level;
            bin_weight[static_cast<std::size_t>(bin)] += 1.0;
        }
    static const char* const kChannel[3] = {"red", "green", "blue"};
    for (int c = 0; c < 3; ++c)
        if (lv[static_cast<std::size_t>(c)].size() < 2) {
            why = std::string("too few unclipped, unshadowed pixels in the ") + kChannel[c] +
                  " channel to estimate the noise (" + std::to_string(lv[static_cast<std::size_t>(c)].size()) +
                  " level bin" + (lv[static_cast<std::size_t>(c)].size() == 1 ? "" : "s") + " of " +
                  std::to_string(need) + " windows; 2 needed)";
            return curve;
        }
    // One level per bin any channel sampled (the mean of the channels' mean levels there, so within the
    // bin); a channel without samples in a bin interpolated between its own bins, held beyond its ends.
    auto channel_at = [&](int c, double level) {
        const auto& l = lv[static_cast<std::size_t>(c)];
        const auto& v = sg[static_cast<std::size_t>(c)];
        if (level <= l.front()) return v.front();
        if (level >= l.back()) return v.back();
        const std::size_t k = static_cast<std::size_t>(std::upper_bound(l.begin(), l.end(), level) - l.begin());
        const double t = (level - l[k - 1]) / (l[k] - l[k - 1]);
        return v[k - 1] + t * (v[k] - v[k - 1]);
    };
    std::vector<double> levels;
    for (int bin = 0; bin < bins; ++bin)
        if (used[static_cast<std::size_t>(bin)])
            levels.push_back(bin_level[static_cast<std::size_t>(bin)] / bin_weight[static_cast<std::size_t>(bin)]);
    // Beyond the frames' levels, each end held every 16 codes out to 0 and 255 (as sigma_at() holds a curve's
    // ends), so that the quadratic fit does not extrapolate.
    std::vector<double> all;
    for (double l = levels.front() - 16.0; l > 0.0; l -= 16.0) all.insert(all.begin(), l);
    all.insert(all.end(), levels.begin(), levels.end());
    for (double l = levels.back() + 16.0; l < 255.0; l += 16.0) all.push_back(l);
    for (double l : all) {
        curve.level.push_back(static_cast<float>(l));
        for (int c = 0; c < 3; ++c) curve.sigma[static_cast<std::size_t>(c)].push_back(static_cast<float>(channel_at(c, l)));
    }
    // The PoolingRatios where a channel has enough windows (else 1: independent pixels), held in range.
    for (int c = 0; c < 3; ++c) {
        const std::uint32_t n = ratio_count[static_cast<std::size_t>(c)];
        if (n < 4 * need) continue;
        const std::uint32_t* rh = &ratio_hist[static_cast<std::size_t>(c * kEstimates * kSteps)];
        const double broad = histogram_median(rh, kSteps, n);
        if (!(broad > 0.0)) continue;
        auto ratio_of = [&](int e, std::uint32_t total) {
            const double m = histogram_median(rh + static_cast<std::size_t>(e * kSteps), kSteps, total) / broad;
            return static_cast<float>(std::clamp(m * m, static_cast<double>(PoolingRatios::kMin),
                                                 static_cast<double>(PoolingRatios::kMax)));
        };
        const std::size_t k = static_cast<std::size_t>(c);
        curve.pooling.sharp[k] = ratio_of(kSharp, n);
        curve.pooling.line[k] = ratio_of(kLine, 2 * n);
        curve.pooling.diagonal[k] = ratio_of(kDiagonal, 2 * n);
    }
    curve.pooling = curve.pooling.snapped();
    return curve;
}

} // namespace rfcam
