// SPDX-License-Identifier: MIT
// Duty-cycle patterns of the standard LED states (M1, M2, white, flashes, channels).
#include "rfcam/rig/patterns.hpp"

#include <algorithm>
#include <cmath>

namespace rfcam::sim {

std::array<double, 3> hue_rgb(double hue_deg) {
    // The same hexcone as the appliance's hue_to_rgb, without rounding.
    const double h = wrap_deg(hue_deg) / 60.0;
    const double x = 1.0 - std::abs(std::fmod(h, 2.0) - 1.0);
    switch (static_cast<int>(h)) {
    case 0: return {1.0, x, 0.0};
    case 1: return {x, 1.0, 0.0};
    case 2: return {0.0, 1.0, x};
    case 3: return {0.0, x, 1.0};
    case 4: return {x, 0.0, 1.0};
    default: return {1.0, 0.0, x};
    }
}

std::vector<float> duty_hues(const Rig& rig, double hue_offset_deg, bool balance) {
    const std::size_t n = rig.leds.size();
    std::vector<std::array<double, 3>> rgb(n);
    std::array<double, 3> sum{0.0, 0.0, 0.0};
    for (std::size_t i = 0; i < n; ++i) {
        rgb[i] = hue_rgb(rig.leds[i].hue_deg + hue_offset_deg);
        for (std::size_t c = 0; c < 3; ++c) sum[c] += rgb[i][c];
    }
    if (balance && sum[0] > 0.0 && sum[1] > 0.0 && sum[2] > 0.0) {
        // Scale each channel to the mean sum so the whole ring mixes to gray,
        // then bring the largest duty back to 1. Rings whose hues already sum
        // to gray are left exactly as they are.
        const double mean = (sum[0] + sum[1] + sum[2]) / 3.0;
        double peak = 0.0;
        for (auto& c : rgb)
            for (std::size_t k = 0; k < 3; ++k) peak = std::max(peak, c[k] *= mean / sum[k]);
        for (auto& c : rgb)
            for (double& v : c) v /= peak;
    }
    std::vector<float> duty(3 * n);
    for (std::size_t i = 0; i < n; ++i)
        for (std::size_t c = 0; c < 3; ++c) duty[3 * i + c] = static_cast<float>(rgb[i][c]);
    return duty;
}

std::vector<float> duty_m1(const Rig& rig) { return duty_hues(rig, 0.0); }
std::vector<float> duty_m2(const Rig& rig) { return duty_hues(rig, 180.0); }

std::vector<float> duty_white(const Rig& rig) {
    const std::vector<float> m1 = duty_m1(rig);
    double mean = 0.0;
    for (float d : m1) mean += d;
    mean /= static_cast<double>(std::max<std::size_t>(1, m1.size()));
    return std::vector<float>(m1.size(), static_cast<float>(mean));
}

std::vector<float> duty_flash(const Rig& rig, int led) {
    std::vector<float> duty(3 * rig.leds.size(), 0.0f);
    if (led >= 0 && led < rig.size())
        std::fill_n(duty.begin() + 3 * led, 3, 1.0f);
    return duty;
}

std::vector<float> duty_off(const Rig& rig) { return std::vector<float>(3 * rig.leds.size(), 0.0f); }

std::vector<float> duty_channel(const Rig& rig, int led, int channel, float level) {
    std::vector<float> duty(3 * rig.leds.size(), 0.0f);
    if (channel < 0 || channel > 2) return duty;
    for (int i = 0; i < rig.size(); ++i)
        if (led < 0 || led == i) duty[static_cast<std::size_t>(3 * i + channel)] = level;
    return duty;
}

} // namespace rfcam::sim
