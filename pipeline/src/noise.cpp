// SPDX-License-Identifier: MIT
// Noise curves (photon transfer in output code values) and their quadratic fit.
#include "rfcam/pipeline/noise.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace rfcam {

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
    return {};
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

NoiseCurve estimate_noise_curve(const ColorView& m1, const ColorView& m2, std::string& why,
                                const NoiseEstimateOptions& o) {
    why.clear();
    NoiseCurve curve;
    if (m1.empty() || m2.empty() || m1.width != m2.width || m1.height != m2.height) {
        why = "the noise estimate needs two frames of one size";
        return curve;
    }
    if (m1.width < 3 || m1.height < 3) {
        why = "the noise estimate needs frames of at least 3x3 pixels";
        return curve;
    }
    const int bin_codes = std::clamp(o.bin_codes, 1, 128);
    const int bins = (255 + bin_codes) / bin_codes;
    // |r| histogram per channel and level bin, in steps of 1/64 code up to 32 codes (larger ones in the last step).
    constexpr int kSteps = 32 * 64;
    std::vector<std::uint32_t> hist(static_cast<std::size_t>(3 * bins * kSteps), 0u);
    std::vector<double> level_sum(static_cast<std::size_t>(3 * bins), 0.0);
    std::vector<std::uint32_t> count(static_cast<std::size_t>(3 * bins), 0u);
    const double max_ratio = std::max(1.0, o.max_ratio);
    const int ca[3] = {m1.order == ChannelOrder::BGR ? 2 : 0, 1, m1.order == ChannelOrder::BGR ? 0 : 2};
    const int cb[3] = {m2.order == ChannelOrder::BGR ? 2 : 0, 1, m2.order == ChannelOrder::BGR ? 0 : 2};
    static constexpr int kLap[9] = {1, -2, 1, -2, 4, -2, 1, -2, 1};
    for (int y = 1; y + 1 < m1.height; ++y) {
        const std::uint8_t* a[3] = {m1.row(y - 1), m1.row(y), m1.row(y + 1)};
        const std::uint8_t* b[3] = {m2.row(y - 1), m2.row(y), m2.row(y + 1)};
        for (int x = 1; x + 1 < m1.width; ++x)
            for (int c = 0; c < 3; ++c) {
                int sa = 0, sb = 0, la = 0, lb = 0, lo = 255, hi = 0;
                for (int dy = 0, k = 0; dy < 3; ++dy)
                    for (int dx = -1; dx <= 1; ++dx, ++k) {
                        const int va = a[dy][3 * (x + dx) + ca[c]], vb = b[dy][3 * (x + dx) + cb[c]];
                        sa += va, sb += vb, la += kLap[k] * va, lb += kLap[k] * vb;
                        lo = std::min({lo, va, vb}), hi = std::max({hi, va, vb});
                    }
                if (lo <= 0 || hi >= 255) continue; // clipped: its noise is not the sensor's
                const double alpha = static_cast<double>(sa) / sb;
                if (alpha > max_ratio || alpha * max_ratio < 1.0) continue; // a shadow or a colour step
                const double r = std::abs(la - alpha * lb) / (6.0 * std::sqrt(1.0 + alpha * alpha));
                const int bin = std::min(bins - 1, (sa + sb) / (18 * bin_codes));
                const std::size_t cell = static_cast<std::size_t>(c * bins + bin);
                const int step = std::min(kSteps - 1, static_cast<int>(r * 64.0));
                ++hist[cell * kSteps + static_cast<std::size_t>(step)];
                level_sum[cell] += (sa + sb) / 18.0;
                ++count[cell];
            }
    }
    const std::uint32_t need = static_cast<std::uint32_t>(std::max(1, o.min_samples));
    // Per channel, sigma at each level bin with enough windows: the median of |r| (interpolated within its
    // histogram step) over the Gaussian's 0.6745.
    std::array<std::vector<double>, 3> lv, sg;
    std::vector<char> used(static_cast<std::size_t>(bins), 0);
    std::vector<double> bin_level(static_cast<std::size_t>(bins), 0.0), bin_weight(static_cast<std::size_t>(bins), 0.0);
    for (int c = 0; c < 3; ++c)
        for (int bin = 0; bin < bins; ++bin) {
            const std::size_t cell = static_cast<std::size_t>(c * bins + bin);
            if (count[cell] < need) continue;
            const std::uint32_t* h = &hist[cell * kSteps];
            const double half = count[cell] / 2.0;
            double below = 0.0, median = 0.0;
            for (int k = 0; k < kSteps; ++k) {
                if (below + h[k] >= half) {
                    median = (k + (half - below) / std::max<std::uint32_t>(h[k], 1u)) / 64.0;
                    break;
                }
                below += h[k];
            }
            const double level = level_sum[cell] / count[cell];
            lv[static_cast<std::size_t>(c)].push_back(level);
            sg[static_cast<std::size_t>(c)].push_back(std::clamp(median / 0.6744898, 0.05, 128.0));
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
    return curve;
}

} // namespace rfcam
