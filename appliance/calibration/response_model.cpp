// SPDX-License-Identifier: MIT
// One RGB LED as the camera sees it: the fitted response and the bounded duty solve.
#include "response_model.hpp"

#include "rfcam/rig/patterns.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>

namespace rfcam::calib {

Vec3d LedModel::offset() const {
    Vec3d b{};
    for (std::size_t c = 0; c < 3; ++c)
        for (std::size_t k = 0; k < 3; ++k) b[c] -= a[c][k] * dead_zone[k];
    return b;
}

Vec3d LedModel::predict(const Vec3d& duty) const {
    Vec3d o{};
    for (std::size_t k = 0; k < 3; ++k) {
        const double on = std::max(0.0, duty[k] - dead_zone[k]);
        for (std::size_t c = 0; c < 3; ++c) o[c] += a[c][k] * on;
    }
    return o;
}

std::string fit_led(const std::vector<Sample>& samples, LedModel& out) {
    LedModel m;
    // Samples inside a dead zone carry no slope: only lit samples (diagonal
    // channel clearly above the noise of the ambient-subtracted mean) are fitted.
    constexpr double kLitFloor = 0.01; // fraction of full scale (2.5 DN)
    for (int k = 0; k < 3; ++k) {
        std::vector<const Sample*> lit;
        for (const Sample& s : samples)
            if (s.channel == k && s.rgb[static_cast<std::size_t>(k)] > kLitFloor) lit.push_back(&s);
        if (lit.size() < 2)
            return "sub-LED " + std::string(1, "RGB"[k]) + " lit in fewer than 2 sweep steps (" +
                   std::to_string(lit.size()) + "): no response to fit";
        Eigen::MatrixXd x(static_cast<Eigen::Index>(lit.size()), 2);
        Eigen::MatrixXd y(static_cast<Eigen::Index>(lit.size()), 3);
        for (std::size_t i = 0; i < lit.size(); ++i) {
            const auto r = static_cast<Eigen::Index>(i);
            x(r, 0) = lit[i]->duty;
            x(r, 1) = 1.0;
            for (int c = 0; c < 3; ++c) y(r, c) = lit[i]->rgb[static_cast<std::size_t>(c)];
        }
        const Eigen::MatrixXd coef = x.colPivHouseholderQr().solve(y); // 2 x 3: slope, intercept
        const Eigen::Vector3d slope = coef.row(0).transpose(), intercept = coef.row(1).transpose();
        const auto ku = static_cast<std::size_t>(k);
        if (!(slope(k) > 0.0) || !std::isfinite(slope(k)))
            return "sub-LED " + std::string(1, "RGB"[k]) + " does not get brighter with its duty cycle";
        // The line meets zero light at the dead zone: intercept = -slope * t.
        const double t = -slope.dot(intercept) / slope.squaredNorm();
        m.dead_zone[ku] = std::clamp(t, 0.0, 0.95);
        for (std::size_t c = 0; c < 3; ++c) m.a[c][ku] = slope(static_cast<Eigen::Index>(c));
    }
    double scale = 0.0;
    for (std::size_t k = 0; k < 3; ++k) scale += m.a[k][k] / 3.0;
    double sum2 = 0.0;
    std::size_t n = 0;
    for (const Sample& s : samples) {
        Vec3d d{};
        d[static_cast<std::size_t>(s.channel)] = s.duty;
        const Vec3d p = m.predict(d);
        for (std::size_t c = 0; c < 3; ++c) sum2 += (s.rgb[c] - p[c]) * (s.rgb[c] - p[c]);
        n += 3;
    }
    m.residual = n ? std::sqrt(sum2 / static_cast<double>(n)) / scale : 0.0;
    out = m;
    return {};
}

Vec3d box_least_squares(const std::vector<Vec3d>& rows, const std::vector<double>& rhs, const Vec3d& lo,
                        const Vec3d& hi) {
    const auto m = static_cast<Eigen::Index>(rows.size());
    Eigen::MatrixXd a(m, 3);
    Eigen::VectorXd y(m);
    for (Eigen::Index r = 0; r < m; ++r) {
        for (Eigen::Index c = 0; c < 3; ++c) a(r, c) = rows[static_cast<std::size_t>(r)][static_cast<std::size_t>(c)];
        y(r) = rhs[static_cast<std::size_t>(r)];
    }
    // A convex QP over a box: its minimizer has some variables at a bound and
    // the rest at the unconstrained minimum of what is left. With 3 variables
    // all 27 active sets are cheap, and every feasible candidate is a point of
    // the box, so the best feasible one is the exact optimum.
    Vec3d best{};
    for (std::size_t k = 0; k < 3; ++k) best[k] = std::clamp(0.0, lo[k], hi[k]);
    double best_cost = std::numeric_limits<double>::infinity();
    constexpr double kEps = 1e-12;
    for (int code = 0; code < 27; ++code) {
        int state[3] = {code % 3, (code / 3) % 3, code / 9}; // 0 free, 1 at lo, 2 at hi
        Eigen::Vector3d x = Eigen::Vector3d::Zero();
        std::vector<Eigen::Index> free;
        for (int k = 0; k < 3; ++k) {
            const auto ku = static_cast<std::size_t>(k);
            if (state[k] == 0) free.push_back(k);
            else x(k) = state[k] == 1 ? lo[ku] : hi[ku];
        }
        if (!free.empty()) {
            Eigen::MatrixXd af(m, static_cast<Eigen::Index>(free.size()));
            for (std::size_t j = 0; j < free.size(); ++j) af.col(static_cast<Eigen::Index>(j)) = a.col(free[j]);
            const Eigen::VectorXd r = y - a * x;
            const Eigen::VectorXd xf = af.colPivHouseholderQr().solve(r);
            bool ok = true;
            for (std::size_t j = 0; j < free.size(); ++j) {
                const double v = xf(static_cast<Eigen::Index>(j));
                const auto ku = static_cast<std::size_t>(free[j]);
                if (!std::isfinite(v) || v < lo[ku] - kEps || v > hi[ku] + kEps) ok = false;
                x(free[j]) = std::clamp(v, lo[ku], hi[ku]);
            }
            if (!ok) continue;
        }
        const double cost = (a * x - y).squaredNorm();
        if (cost < best_cost - 1e-15) {
            best_cost = cost;
            for (std::size_t k = 0; k < 3; ++k) best[k] = x(static_cast<Eigen::Index>(k));
        }
    }
    return best;
}

Vec3d solve_duty(const LedModel& model, double hue_deg, double value, double max_duty, double saturation) {
    const std::array<double, 3> t = sim::hue_rgb(hue_deg);
    // Channel order of the target: max, mid, min (ties fall either way; the
    // rows below are the same for both orders then).
    std::array<std::size_t, 3> idx{0, 1, 2};
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t p, std::size_t q) { return t[p] > t[q]; });
    const std::size_t imax = idx[0], imid = idx[1], imin = idx[2];
    const double f = t[imid]; // HSV: (mid - min) = f * (max - min) inside the hue's sextant
    auto through = [&](const Vec3d& w) { // the functional w . (A e) as a row over e
        Vec3d r{};
        for (std::size_t k = 0; k < 3; ++k)
            for (std::size_t c = 0; c < 3; ++c) r[k] += w[c] * model.a[c][k];
        return r;
    };
    auto unit = [](std::size_t c) {
        Vec3d u{};
        u[c] = 1.0;
        return u;
    };
    // Weights: the hue exactly, then the common value (equal brightness
    // across LEDs), then saturation: with cross-talk full saturation is out
    // of reach, and that is what gives. An asked saturation is reachable
    // (the caller checked), so it is held as firmly as the value.
    const bool full = !(saturation >= 0.0);
    const double sat = full ? 1.0 : std::min(1.0, saturation);
    constexpr double kHue = 1000.0, kValue = 30.0;
    const double kSat = full ? 1.0 : 30.0;
    const double floor_v = value * (1.0 - sat); // HSV: min = V (1 - s), mid = min + f (V - min)
    Vec3d hue_w{};
    for (std::size_t c = 0; c < 3; ++c)
        hue_w[c] = kHue * (unit(imid)[c] - unit(imin)[c] - f * (unit(imax)[c] - unit(imin)[c]));
    std::vector<Vec3d> rows;
    std::vector<double> rhs;
    rows.push_back(through(hue_w));
    rhs.push_back(0.0);
    Vec3d vw{};
    vw[imax] = kValue;
    rows.push_back(through(vw));
    rhs.push_back(kValue * value);
    Vec3d mw{};
    mw[imid] = kSat;
    rows.push_back(through(mw));
    rhs.push_back(kSat * (floor_v + f * (value - floor_v)));
    Vec3d nw{};
    nw[imin] = kSat;
    rows.push_back(through(nw));
    rhs.push_back(kSat * floor_v);
    // Unknowns: the lit part of each duty, e = duty - dead zone, in [0, max - t].
    Vec3d lo{}, hi{};
    for (std::size_t k = 0; k < 3; ++k) hi[k] = std::max(0.0, max_duty - model.dead_zone[k]);
    const Vec3d e = box_least_squares(rows, rhs, lo, hi);
    Vec3d duty{};
    for (std::size_t k = 0; k < 3; ++k)
        duty[k] = e[k] > 1e-9 ? std::min(max_duty, e[k] + model.dead_zone[k]) : 0.0;
    return duty;
}

HueSat hue_sat(const Vec3d& rgb_in) {
    const double r = std::max(0.0, rgb_in[0]), g = std::max(0.0, rgb_in[1]), b = std::max(0.0, rgb_in[2]);
    const double v = std::max({r, g, b}), d = v - std::min({r, g, b});
    HueSat o;
    o.value = v;
    o.saturation = v > 0.0 ? d / v : 0.0;
    if (d <= 0.0) return o;
    double h;
    if (v == r) h = 60.0 * (g - b) / d;
    else if (v == g) h = 60.0 * (b - r) / d + 120.0;
    else h = 60.0 * (r - g) / d + 240.0;
    if (h < 0.0) h += 360.0;
    o.hue_deg = h >= 360.0 ? h - 360.0 : h;
    return o;
}

} // namespace rfcam::calib
