// SPDX-License-Identifier: MIT
// Noise curves (photon transfer in output code values) and their quadratic fit.
#include "rfcam/pipeline/noise.hpp"

#include <algorithm>
#include <cmath>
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

} // namespace rfcam
