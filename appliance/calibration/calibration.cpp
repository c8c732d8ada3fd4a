// SPDX-License-Identifier: MIT
// The calibration routine: sweep every sub-LED, fit each LED's response, solve the duties, verify.
#include "calibration.hpp"

#include "rfcam/pipeline/hsv.hpp"
#include "rfcam/rig/patterns.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <ctime>

namespace rfcam::calib {

namespace {

constexpr const char* kChannel[3] = {"R", "G", "B"};

std::string fmt(double v, int digits = 3) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

std::string pct(double v) { return fmt(100.0 * v, 2) + "%"; }

std::string signed_deg(double v) {
    char b[64];
    std::snprintf(b, sizeof b, "%+.1f", v);
    return b;
}

/// Signed hue difference measured - target in (-180, 180].
double hue_diff(double measured_deg, double target_deg) {
    double d = std::fmod(measured_deg - target_deg, 360.0);
    if (d > 180.0) d -= 360.0;
    if (d <= -180.0) d += 360.0;
    return d;
}

std::string utc_now() {
    const std::time_t t = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&t, &tm);
    char b[32];
    std::strftime(b, sizeof b, "%Y-%m-%dT%H:%M:%SZ", &tm);
    return b;
}

struct Runner {
    Runner(CalibrationRig& r, const CalibrationOptions& o, const ProgressFn& p, const std::atomic<bool>* c,
           CalibrationResult& out)
        : rig(r), opt(o), progress(p), cancel(c), res(out) {}

    CalibrationRig& rig;
    const CalibrationOptions& opt;
    const ProgressFn& progress;
    const std::atomic<bool>* cancel;
    CalibrationResult& res;
    int n = 0;
    std::array<int, 4> roi{};
    bool roi_set = false;
    ColorImage frame, frame2;
    std::vector<double> duty;
    CameraTone tone;
    std::array<double, 256> linear{}; // tone.decode_table()

    void say(const std::string& line) const {
        if (progress) progress(line);
    }

    /// One frame, its region mean (fraction of full scale) and the saturation check.
    std::string shoot(double exposure_ms, const std::string& what, Vec3d& mean) {
        if (cancel && cancel->load()) return "cancelled";
        if (auto e = rig.capture(duty, exposure_ms, frame); !e.empty()) return "capture failed (" + what + "): " + e;
        ++res.frames;
        if (!roi_set) {
            if (frame.width <= 0 || frame.height <= 0) return "capture returned an empty frame";
            roi = resolve_roi(opt.roi, frame.width, frame.height);
            if (roi[2] <= 0 || roi[3] <= 0)
                return "region " + std::to_string(opt.roi[0]) + "," + std::to_string(opt.roi[1]) + "," +
                       std::to_string(opt.roi[2]) + "," + std::to_string(opt.roi[3]) + " lies outside the " +
                       std::to_string(frame.width) + "x" + std::to_string(frame.height) + " frame";
            roi_set = true;
        }
        const RegionStats s = region_stats(frame, roi, &linear);
        if (s.clipped > opt.max_clipped)
            return "target saturated: " + what + " clips " + pct(s.clipped) + " of the region at exposure " +
                   fmt(exposure_ms, 3) + " ms (mean " + fmt(255.0 * s.mean[0], 0) + "," + fmt(255.0 * s.mean[1], 0) +
                   "," + fmt(255.0 * s.mean[2], 0) + " DN); lower exposure-ms or max-duty";
        mean = s.mean;
        return {};
    }

    void set_off() { std::fill(duty.begin(), duty.end(), 0.0); }

    /// EMVA 1288's temporal noise on the white target: per level, every
    /// sub-LED at half max-duty (within the MCU's total limit) for two frames
    /// at the exposure the all-LED fit and the ambient predict for that mean
    /// code. An exposure the camera refuses (shorter than the MCU's flash
    /// delay, say) is doubled, up to 4 times, with the duties lowered to keep
    /// the level (the ambient then takes a larger share); a level that still
    /// fails, or clips at 0 or 255, is skipped. None usable leaves data.noise empty.
    std::string measure_noise(double ring_ms, const Vec3d& amb_ring) {
        const double w = 0.5 * opt.max_duty;
        const Vec3d led = res.ring_model.predict({w, w, w});
        double led_rate = 0.0, amb_rate = 0.0; // linear signal per ms, mean of the channels
        for (std::size_t c = 0; c < 3; ++c) {
            led_rate += led[c] / ring_ms / 3.0;
            amb_rate += std::max(0.0, amb_ring[c]) / ring_ms / 3.0;
        }
        if (!(led_rate > 0.0) || !std::isfinite(led_rate + amb_rate)) {
            say("noise: no light to measure it with; the calibration file gets no [noise]");
            return {};
        }
        // Sub-LED k at a share f of its light at duty w: t_k + f (w - t_k).
        auto light = [&](double f) {
            for (int i = 0; i < n; ++i)
                for (std::size_t k = 0; k < 3; ++k) {
                    const double t = std::min(res.ring_model.dead_zone[k], w);
                    duty[3 * static_cast<std::size_t>(i) + k] = t + f * (w - t);
                }
        };
        std::vector<NoiseSample> samples;
        std::string skipped, first_error;
        auto skip = [&skipped](double level, const std::string& why) {
            skipped += ' ';
            skipped += fmt(level, 0);
            skipped += " (";
            skipped += why;
            skipped += ')';
        };
        double refused_ms = 0.0; // the longest exposure the rig refused so far
        for (double target : opt.noise_levels) {
            const double x = tone.decode(target);
            double e = x / (led_rate + amb_rate), f = 1.0;
            auto longer = [&] { // twice the exposure, the LEDs' share lowered to keep the level
                e *= 2.0;
                f = (x - amb_rate * e) / (led_rate * e);
                return f >= 0.02 && f <= 1.0;
            };
            bool ok = e > 0.0 && std::isfinite(e);
            int attempts = 0;
            while (ok && e <= refused_ms && attempts < 4) ok = longer(), ++attempts;
            std::string err;
            while (ok) {
                light(f);
                err.clear();
                for (ColorImage* img : {&frame, &frame2}) {
                    if (cancel && cancel->load()) return "cancelled";
                    if (err = rig.capture(duty, e, *img); !err.empty()) break;
                    ++res.frames;
                }
                if (err.empty()) break;
                refused_ms = std::max(refused_ms, e);
                if (first_error.empty()) first_error = err;
                ok = ++attempts <= 4 && longer();
            }
            if (!ok) {
                skip(target, err.empty() ? "the ambient light alone is brighter" : "capture failed");
                continue;
            }
            if (frame.width != frame2.width || frame.height != frame2.height || frame.width <= 0) {
                skip(target, "frame sizes differ");
                continue;
            }
            const PairNoise p = pair_noise(frame, frame2, roi);
            if (p.clipped > opt.noise_max_clipped) {
                skip(target, pct(p.clipped) + " clipped");
                continue;
            }
            samples.push_back({e, p.mean, p.sigma, p.sharp_ratio, p.line_ratio, p.diagonal_ratio});
            say("noise level " + fmt(target, 0) + ": exposure " + fmt(e, 3) + " ms, LEDs at " + fmt(100.0 * f, 0) +
                "%, mean " + fmt(p.mean[0], 1) + " " + fmt(p.mean[1], 1) + " " + fmt(p.mean[2], 1) + ", sigma " +
                fmt(p.sigma[0], 2) + " " + fmt(p.sigma[1], 2) + " " + fmt(p.sigma[2], 2));
        }
        std::string note = skipped.empty() ? std::string() : "; skipped:" + skipped;
        if (!first_error.empty()) note += "; exposures lengthened after a refusal (the first: " + first_error + ")";
        res.noise_samples = samples;
        res.data.noise = noise_curve_of(samples, rig.analog_gain(), 1.0, &res.noise_exposure_ms);
        if (auto err = res.data.noise.validate(); !err.empty()) {
            say("noise: no usable level (" + err + "); the calibration file gets no [noise]" + note);
            res.data.noise = NoiseCurve{};
            res.noise_exposure_ms.clear();
            return {};
        }
        const PoolingRatios& pr = res.data.noise.pooling;
        say("noise: " + std::to_string(res.data.noise.level.size()) + " levels " + fmt(res.data.noise.level.front(), 0) +
            ".." + fmt(res.data.noise.level.back(), 0) + " at gain " + fmt(res.data.noise.analog_gain, 2) +
            ", pooling ratios sharp " + fmt(pr.sharp[0], 2) + " " + fmt(pr.sharp[1], 2) + " " + fmt(pr.sharp[2], 2) +
            ", lines " + fmt(pr.line[0], 2) + " " + fmt(pr.line[1], 2) + " " + fmt(pr.line[2], 2) + ", diagonals " +
            fmt(pr.diagonal[0], 2) + " " + fmt(pr.diagonal[1], 2) + " " + fmt(pr.diagonal[2], 2) + note);
        return {};
    }

    std::string run() {
        const Rig ring = rig.rig();
        n = ring.size();
        if (n <= 0) return "the rig has no LEDs";
        if (opt.levels < 2 || opt.levels > 64) return "levels must be 2..64";
        if (!(opt.max_duty > 0.0 && opt.max_duty <= 1.0)) return "max-duty must be in (0, 1]";
        if (!(opt.min_duty > 0.0 && opt.min_duty < opt.max_duty)) return "min-duty must be in (0, max-duty)";
        const double nominal = rig.nominal_exposure_ms();
        const double exp_ms = opt.exposure_ms > 0.0 ? opt.exposure_ms : 2.0 * nominal;
        if (!(exp_ms > 0.0) || !std::isfinite(exp_ms)) return "no exposure: the rig reports none and none was given";
        const double ring_ms = exp_ms / n;
        tone = opt.tone ? *opt.tone : rig.tone_curve();
        linear = tone.decode_table();
        duty.assign(static_cast<std::size_t>(3 * n), 0.0);
        std::vector<double> level(static_cast<std::size_t>(opt.levels));
        for (int j = 0; j < opt.levels; ++j)
            level[static_cast<std::size_t>(j)] = opt.min_duty + (opt.max_duty - opt.min_duty) * j / (opt.levels - 1);

        say("calibrate: " + std::to_string(n) + " LEDs, " + std::to_string(opt.levels) + " duty steps " +
            fmt(opt.min_duty, 2) + ".." + fmt(opt.max_duty, 2) + ", exposure " + fmt(exp_ms, 3) +
            " ms (all-LED sweeps " + fmt(ring_ms, 3) + " ms), " + (opt.per_led ? "per-LED" : "shared") + " response, camera tone " + tone.name());

        // Ambient (and black level) at both exposures: subtracted from every sample.
        Vec3d amb{}, amb_ring{};
        set_off();
        if (auto e = shoot(exp_ms, "the ambient frame", amb); !e.empty()) return e;
        if (auto e = shoot(ring_ms, "the ambient frame", amb_ring); !e.empty()) return e;
        say("ambient: region " + std::to_string(roi[2]) + "x" + std::to_string(roi[3]) + " at " +
            std::to_string(roi[0]) + "," + std::to_string(roi[1]) + ", mean " + fmt(255.0 * amb[0], 1) + " " +
            fmt(255.0 * amb[1], 1) + " " + fmt(255.0 * amb[2], 1) + " DN");

        auto minus = [](const Vec3d& a, const Vec3d& b) { return Vec3d{a[0] - b[0], a[1] - b[1], a[2] - b[2]}; };

        // 1. The paper's sweep: one sub-LED channel of all LEDs together.
        std::vector<Sample> ring_samples;
        for (int k = 0; k < 3; ++k) {
            Vec3d top{};
            for (double d : level) {
                set_off();
                for (int i = 0; i < n; ++i) duty[static_cast<std::size_t>(3 * i + k)] = d;
                Vec3d m{};
                if (auto e = shoot(ring_ms, std::string("all LEDs' ") + kChannel[k] + " at duty " + fmt(d, 2), m);
                    !e.empty())
                    return e;
                top = minus(m, amb_ring);
                ring_samples.push_back({k, d, top});
            }
            say(std::string("sweep ") + kChannel[k] + ", all LEDs: at duty " + fmt(opt.max_duty, 2) + " adds " +
                fmt(255.0 * top[0], 1) + " " + fmt(255.0 * top[1], 1) + " " + fmt(255.0 * top[2], 1) + " DN");
            const double sig = top[static_cast<std::size_t>(k)];
            if (sig < opt.min_signal)
                return std::string("target too dark: all LEDs' ") + kChannel[k] + " at duty " + fmt(opt.max_duty, 2) +
                       " add only " + fmt(255.0 * sig, 1) + " DN over ambient (need " + fmt(255.0 * opt.min_signal, 1) +
                       "); raise exposure-ms, or bring a white target closer";
        }
        if (auto e = fit_led(ring_samples, res.ring_model); !e.empty()) return "fit poor: all LEDs: " + e;
        say("fit all LEDs: residual " + pct(res.ring_model.residual) + ", diagonal " + fmt(res.ring_model.a[0][0]) +
            " " + fmt(res.ring_model.a[1][1]) + " " + fmt(res.ring_model.a[2][2]) + " per duty");
        if (res.ring_model.residual > opt.max_residual)
            return "fit poor: all LEDs: residual " + pct(res.ring_model.residual) + " > " + pct(opt.max_residual) +
                   " (response not linear, flicker, or a moving target?)";

        // 2. The extension: every LED on its own.
        std::vector<LedModel> models(static_cast<std::size_t>(n), res.ring_model);
        if (opt.per_led) {
            for (int i = 0; i < n; ++i) {
                std::vector<Sample> samples;
                for (int k = 0; k < 3; ++k)
                    for (double d : level) {
                        set_off();
                        duty[static_cast<std::size_t>(3 * i + k)] = d;
                        Vec3d m{};
                        if (auto e = shoot(exp_ms, "LED " + std::to_string(i) + " " + kChannel[k] + " at duty " + fmt(d, 2), m);
                            !e.empty())
                            return e;
                        samples.push_back({k, d, minus(m, amb)});
                    }
                LedModel& lm = models[static_cast<std::size_t>(i)];
                for (int k = 0; k < 3; ++k) {
                    double top = 0.0;
                    for (const Sample& s : samples)
                        if (s.channel == k) top = std::max(top, s.rgb[static_cast<std::size_t>(k)]);
                    if (top < opt.min_signal)
                        return "target too dark: LED " + std::to_string(i) + " " + kChannel[k] + " at duty " +
                               fmt(opt.max_duty, 2) + " adds only " + fmt(255.0 * top, 1) + " DN over ambient (need " +
                               fmt(255.0 * opt.min_signal, 1) + "); raise exposure-ms, or check that LED";
                }
                if (auto e = fit_led(samples, lm); !e.empty()) return "fit poor: LED " + std::to_string(i) + ": " + e;
                say("LED " + std::to_string(i) + ": fit residual " + pct(lm.residual) + ", gain " + fmt(lm.a[0][0]) + " " +
                    fmt(lm.a[1][1]) + " " + fmt(lm.a[2][2]) + ", dead zone " + fmt(lm.dead_zone[0]) + " " +
                    fmt(lm.dead_zone[1]) + " " + fmt(lm.dead_zone[2]));
                if (lm.residual > opt.max_residual)
                    return "fit poor: LED " + std::to_string(i) + " residual " + pct(lm.residual) + " > " +
                           pct(opt.max_residual) + " (response not linear, flicker, or a moving target?)";
            }
            double num = 0.0, den = 0.0;
            for (std::size_t c = 0; c < 3; ++c)
                for (std::size_t k = 0; k < 3; ++k) {
                    double mean = 0.0;
                    for (const LedModel& m : models) mean += m.a[c][k] / n;
                    num += (mean - res.ring_model.a[c][k]) * (mean - res.ring_model.a[c][k]);
                    den += res.ring_model.a[c][k] * res.ring_model.a[c][k];
                }
            res.ring_consistency = den > 0.0 ? std::sqrt(num / den) : 0.0;
            say("per-LED fits vs all-LED sweep: " + pct(res.ring_consistency) + " apart");
        }

        // 3. The common value: the largest at which every LED reaches its
        // hue at that value in both patterns within the duty ceiling.
        auto target_of = [&](int i, int slot) {
            return wrap_deg(ring.leds[static_cast<std::size_t>(i)].hue_deg + (slot ? 180.0 : 0.0));
        };
        int limiting = -1, limiting_slot = 0;
        // sat < 0: as saturated as each LED can; else every LED at `sat`.
        auto feasible = [&](double v, double sat, bool note) {
            for (int i = 0; i < n; ++i)
                for (int slot = 0; slot < 2; ++slot) {
                    const LedModel& m = models[static_cast<std::size_t>(i)];
                    const Vec3d d = solve_duty(m, target_of(i, slot), v, opt.max_duty, sat);
                    const HueSat hs = hue_sat(m.predict(d));
                    if (std::abs(hs.value - v) > 2e-3 * v || angle_distance_deg(hs.hue_deg, target_of(i, slot)) > 0.1 ||
                        (sat >= 0.0 && std::abs(hs.saturation - sat) > 2e-3)) {
                        if (note) limiting = i, limiting_slot = slot;
                        return false;
                    }
                }
            return true;
        };
        double vmax = 0.0;
        for (const LedModel& m : models)
            for (std::size_t c = 0; c < 3; ++c) vmax = std::max(vmax, (m.a[c][0] + m.a[c][1] + m.a[c][2]) * opt.max_duty);
        auto largest_value = [&](double sat, double& value_out) {
            double lo = 1e-3 * vmax, hi = vmax;
            if (!feasible(lo, sat, false)) return false;
            for (int it = 0; it < 40; ++it) {
                const double mid = 0.5 * (lo + hi);
                (feasible(mid, sat, false) ? lo : hi) = mid;
            }
            feasible(hi, sat, true);
            value_out = lo;
            return true;
        };
        double value = 0.0;
        if (!largest_value(-1.0, value))
            return "no duties light every LED at its hue (a sub-LED without light?); check the LEDs";
        // Equal saturation as well as equal value: the ring's colors then sum
        // to gray in M1 and in M2 (non-shadow regions stay neutral), which
        // unequal cross-talk would otherwise break.
        double saturation = 1.0;
        for (int i = 0; i < n; ++i)
            for (int slot = 0; slot < 2; ++slot) {
                const LedModel& m = models[static_cast<std::size_t>(i)];
                saturation = std::min(saturation,
                                      hue_sat(m.predict(solve_duty(m, target_of(i, slot), value, opt.max_duty))).saturation);
            }
        saturation = std::max(0.0, saturation - 1e-3);
        if (!largest_value(saturation, value))
            return "no duties light every LED at saturation " + fmt(saturation, 3) + "; check the LEDs";
        say("solve: common value " + fmt(value) + " of full scale at " + fmt(exp_ms, 3) + " ms, saturation " +
            fmt(saturation) + (limiting >= 0 ? " (limited by LED " + std::to_string(limiting) + (limiting_slot ? " H-bar)" : " H)") : ""));

        CalibrationData& data = res.data;
        data = CalibrationData{};
        data.created_utc = utc_now();
        data.source = rig.describe();
        data.method = opt.per_led ? "per-led" : "shared";
        data.exposure_ms = exp_ms;
        data.max_duty = opt.max_duty;
        data.value = value;
        data.saturation = saturation;
        data.roi = roi;
        data.tone_curve = tone.name();
        data.leds.resize(static_cast<std::size_t>(n));
        res.leds.assign(static_cast<std::size_t>(n), LedReport{});
        for (int i = 0; i < n; ++i) {
            LedCalibration& lc = data.leds[static_cast<std::size_t>(i)];
            LedReport& rep = res.leds[static_cast<std::size_t>(i)];
            lc.angle_deg = ring.leds[static_cast<std::size_t>(i)].angle_deg;
            lc.hue_deg = ring.leds[static_cast<std::size_t>(i)].hue_deg;
            lc.model = models[static_cast<std::size_t>(i)];
            lc.h_duty = solve_duty(lc.model, target_of(i, 0), value, opt.max_duty, saturation);
            lc.hbar_duty = solve_duty(lc.model, target_of(i, 1), value, opt.max_duty, saturation);
            rep.target_hue_deg = lc.hue_deg;
            rep.model_saturation = 1.0;
            for (int slot = 0; slot < 2; ++slot) {
                const HueSat hs = hue_sat(lc.model.predict(slot ? lc.hbar_duty : lc.h_duty));
                rep.model_hue_error_deg = std::max(rep.model_hue_error_deg, angle_distance_deg(hs.hue_deg, target_of(i, slot)));
                rep.model_saturation = std::min(rep.model_saturation, hs.saturation);
            }
        }

        // 4. Before: the ideal HSV duties, as an uncalibrated ring lights them.
        auto measure_led = [&](int i, const Vec3d& d, const std::string& what, HueSat& out) -> std::string {
            set_off();
            for (std::size_t k = 0; k < 3; ++k) duty[static_cast<std::size_t>(3 * i) + k] = d[k];
            Vec3d m{};
            if (auto e = shoot(exp_ms, what, m); !e.empty()) return e;
            out = hue_sat(minus(m, amb));
            return {};
        };
        if (opt.measure_naive) {
            for (int i = 0; i < n; ++i) {
                LedReport& rep = res.leds[static_cast<std::size_t>(i)];
                rep.naive_saturation = 1.0;
                for (int slot = 0; slot < 2; ++slot) {
                    const auto ideal = sim::hue_rgb(target_of(i, slot));
                    const Vec3d d{ideal[0] * opt.max_duty, ideal[1] * opt.max_duty, ideal[2] * opt.max_duty};
                    HueSat hs;
                    if (auto e = measure_led(i, d, "LED " + std::to_string(i) + " uncalibrated", hs); !e.empty()) return e;
                    const double err = std::abs(hue_diff(hs.hue_deg, target_of(i, slot)));
                    (slot ? rep.naive_hbar_hue_error_deg : rep.naive_hue_error_deg) = err;
                    rep.naive_saturation = std::min(rep.naive_saturation, hs.saturation);
                    res.worst_naive_hue_error_deg = std::max(res.worst_naive_hue_error_deg, err);
                }
            }
            say("before: worst hue error " + fmt(res.worst_naive_hue_error_deg, 1) + " deg with the ideal HSV duties");
        }

        // 5. Verify: each LED alone with its solved duties.
        for (int i = 0; i < n; ++i) {
            LedCalibration& lc = data.leds[static_cast<std::size_t>(i)];
            LedReport& rep = res.leds[static_cast<std::size_t>(i)];
            rep.saturation = 1.0;
            std::string line = "LED " + std::to_string(i) + ":";
            for (int slot = 0; slot < 2; ++slot) {
                HueSat hs;
                if (auto e = measure_led(i, slot ? lc.hbar_duty : lc.h_duty, "LED " + std::to_string(i) + " verify", hs);
                    !e.empty())
                    return e;
                const double err = hue_diff(hs.hue_deg, target_of(i, slot));
                (slot ? lc.hbar_hue_deg : lc.h_hue_deg) = hs.hue_deg;
                (slot ? lc.hbar_saturation : lc.h_saturation) = hs.saturation;
                rep.hue_error_deg = std::max(rep.hue_error_deg, std::abs(err));
                rep.saturation = std::min(rep.saturation, hs.saturation);
                const double verr = value > 0.0 ? hs.value / value - 1.0 : 0.0;
                if (std::abs(verr) > std::abs(rep.value_error)) rep.value_error = verr;
                line += std::string(slot ? "; H-bar" : " H") + " hue " + fmt(hs.hue_deg, 1) + " (target " +
                        fmt(target_of(i, slot), 1) + ", " + signed_deg(err) + ") sat " + fmt(hs.saturation, 2);
            }
            if (rep.naive_hue_error_deg >= 0.0)
                line += "; before " + fmt(std::max(rep.naive_hue_error_deg, rep.naive_hbar_hue_error_deg), 1) + " deg";
            say(line);
            res.worst_hue_error_deg = std::max(res.worst_hue_error_deg, rep.hue_error_deg);
        }
        if (res.worst_hue_error_deg > opt.max_hue_error_deg) {
            int worst = 0;
            for (int i = 0; i < n; ++i)
                if (res.leds[static_cast<std::size_t>(i)].hue_error_deg > res.leds[static_cast<std::size_t>(worst)].hue_error_deg)
                    worst = i;
            return "verification failed: LED " + std::to_string(worst) + " measures " + fmt(res.worst_hue_error_deg, 1) +
                   " deg off its hue (limit " + fmt(opt.max_hue_error_deg, 1) + "); did the target or light change?";
        }

        // 6. The noise curve, on the same white target.
        if (opt.measure_noise)
            if (auto e = measure_noise(ring_ms, amb_ring); !e.empty()) return e;
        say("verified: worst hue error " + fmt(res.worst_hue_error_deg, 2) + " deg after, " +
            (opt.measure_naive ? fmt(res.worst_naive_hue_error_deg, 1) + " deg before, " : std::string()) +
            std::to_string(res.frames) + " frames");
        return {};
    }
};

bool parse_double(const std::string& s, double& out) {
    const char* b = s.data();
    const char* e = b + s.size();
    auto r = std::from_chars(b, e, out);
    return r.ec == std::errc() && r.ptr == e && std::isfinite(out);
}

bool parse_int(const std::string& s, int& out) {
    const char* b = s.data();
    const char* e = b + s.size();
    auto r = std::from_chars(b, e, out);
    return r.ec == std::errc() && r.ptr == e;
}

} // namespace

std::array<int, 4> resolve_roi(const std::array<int, 4>& roi, int width, int height) {
    if (roi[2] <= 0 || roi[3] <= 0) return {width / 4, height / 4, std::max(1, width / 2), std::max(1, height / 2)};
    const int x0 = std::clamp(roi[0], 0, width), y0 = std::clamp(roi[1], 0, height);
    const int x1 = std::clamp(roi[0] + roi[2], 0, width), y1 = std::clamp(roi[1] + roi[3], 0, height);
    return {x0, y0, x1 - x0, y1 - y0};
}

RegionStats region_stats(const ColorImage& image, const std::array<int, 4>& roi, const std::array<double, 256>* decode) {
    RegionStats s;
    // Histograms per channel: the mean of any per-code function is then exact and cheap.
    std::array<std::array<long, 256>, 3> hist{};
    long clipped = 0, count = 0;
    for (int y = roi[1]; y < roi[1] + roi[3]; ++y) {
        const std::uint8_t* p = image.pixels.data() + (static_cast<std::size_t>(y) * image.width + roi[0]) * 3;
        for (int x = 0; x < roi[2]; ++x, p += 3) {
            ++hist[0][p[0]], ++hist[1][p[1]], ++hist[2][p[2]];
            clipped += (p[0] >= 254 || p[1] >= 254 || p[2] >= 254) ? 1 : 0;
            ++count;
        }
    }
    if (count == 0) return s;
    for (std::size_t c = 0; c < 3; ++c) {
        double sum = 0.0;
        for (std::size_t v = 0; v < 256; ++v)
            sum += static_cast<double>(hist[c][v]) * (decode ? (*decode)[v] : static_cast<double>(v) / 255.0);
        s.mean[c] = sum / static_cast<double>(count);
    }
    s.clipped = static_cast<double>(clipped) / static_cast<double>(count);
    return s;
}

PairNoise pair_noise(const ColorImage& a, const ColorImage& b, const std::array<int, 4>& roi) {
    PairNoise r;
    double sum[3] = {0.0, 0.0, 0.0}, dsum[3] = {0.0, 0.0, 0.0}, dsq[3] = {0.0, 0.0, 0.0};
    long clip[3] = {0, 0, 0}, count = 0;
    for (int y = roi[1]; y < roi[1] + roi[3]; ++y) {
        const std::size_t row = (static_cast<std::size_t>(y) * a.width + roi[0]) * 3;
        const std::uint8_t* p = a.pixels.data() + row;
        const std::uint8_t* q = b.pixels.data() + row;
        for (int x = 0; x < roi[2]; ++x, p += 3, q += 3) {
            for (std::size_t c = 0; c < 3; ++c) {
                const int u = p[c], v = q[c], d = u - v;
                sum[c] += u + v;
                dsum[c] += d;
                dsq[c] += static_cast<double>(d * d);
                clip[c] += (u == 0 || u == 255 || v == 0 || v == 255) ? 1 : 0;
            }
            ++count;
        }
    }
    if (count < 2) return r;
    const double n = static_cast<double>(count);
    for (std::size_t c = 0; c < 3; ++c) {
        r.mean[c] = sum[c] / (2.0 * n);
        const double md = dsum[c] / n;
        const double var_d = std::max(0.0, (dsq[c] - n * md * md) / (n - 1.0));
        r.pixel_sigma[c] = r.sigma[c] = std::sqrt(var_d / 2.0);
        r.clipped = std::max(r.clipped, static_cast<double>(clip[c]) / n);
    }
    // At the extractor's scale (NoiseCurve): the difference pooled (1 2 1) x (1 2 1) / 16 over the region's
    // interior, its variance over the pooling's gain for independent pixels (kPoolGain2, 36 / 256).
    // The same for the extractor's other estimates (PoolingRatios): the sharp pooling (the centre's weight
    // 4 + kSharpCentre) and the three-pixel lines, each variance over its sum of squared weights, over the 3x3
    // pooling's. The frames' difference is noise alone, so nothing else enters.
    if (roi[2] >= 3 && roi[3] >= 3) {
        double psum[3][kLightEstimates] = {}, psq[3][kLightEstimates] = {};
        long pn = 0;
        for (int y = roi[1] + 1; y + 1 < roi[1] + roi[3]; ++y)
            for (int x = roi[0] + 1; x + 1 < roi[0] + roi[2]; ++x) {
                for (std::size_t c = 0; c < 3; ++c) {
                    int d[3][3];
                    for (int dy = -1; dy <= 1; ++dy)
                        for (int dx = -1; dx <= 1; ++dx) {
                            const std::size_t i = (static_cast<std::size_t>(y + dy) * a.width + (x + dx)) * 3 + c;
                            d[dy + 1][dx + 1] = a.pixels[i] - b.pixels[i];
                        }
                    for (int k = 0; k < kLightEstimates; ++k) {
                        int acc = 0; // kLightEstimateWeights[k] over the window
                        for (int j = 0; j < 3; ++j)
                            for (int i = 0; i < 3; ++i) acc += kLightEstimateWeights[k][j][i] * d[j][i];
                        const double v = acc;
                        psum[c][k] += v, psq[c][k] += v * v;
                    }
                }
                ++pn;
            }
        if (pn >= 2) {
            const double m = static_cast<double>(pn);
            for (std::size_t c = 0; c < 3; ++c) {
                double var[kLightEstimates];
                for (int k = 0; k < kLightEstimates; ++k) {
                    const double md = psum[c][k] / m;
                    var[k] = std::max(0.0, (psq[c][k] - m * md * md) / (m - 1.0)) / light_estimate_w2(k);
                }
                // var[kBroadPooling] is the pooled difference's variance over 36, i.e. (pooled / 16)^2 over 36 / 256.
                r.sigma[c] = std::sqrt(var[kBroadPooling] / 2.0);
                if (var[kBroadPooling] > 0.0) {
                    r.sharp_ratio[c] = var[kSharpPooling] / var[kBroadPooling];
                    r.line_ratio[c] = 0.5 * (var[kRowLine] + var[kColumnLine]) / var[kBroadPooling];
                    r.diagonal_ratio[c] = 0.5 * (var[kDownLine] + var[kUpLine]) / var[kBroadPooling];
                }
            }
        }
    }
    return r;
}

NoiseCurve noise_curve_of(const std::vector<NoiseSample>& samples, double analog_gain, double merge_codes,
                          std::vector<double>* exposure_ms) {
    NoiseCurve curve;
    curve.analog_gain = analog_gain;
    if (exposure_ms) exposure_ms->clear();
    // Common levels: each sample's mean over the channels, sorted, near-equal ones merged.
    struct Level {
        double level, exposure;
        int count;
    };
    std::vector<Level> levels;
    for (const NoiseSample& s : samples) {
        bool ok = s.exposure_ms >= 0.0;
        for (std::size_t c = 0; c < 3; ++c) ok = ok && std::isfinite(s.mean[c]) && std::isfinite(s.sigma[c]) && s.sigma[c] > 0.0;
        if (ok) levels.push_back({(s.mean[0] + s.mean[1] + s.mean[2]) / 3.0, s.exposure_ms, 1});
    }
    std::sort(levels.begin(), levels.end(), [](const Level& a, const Level& b) { return a.level < b.level; });
    std::vector<Level> merged;
    for (const Level& l : levels) {
        if (!merged.empty() && l.level - merged.back().level / merged.back().count < merge_codes) {
            merged.back().level += l.level, merged.back().exposure += l.exposure, ++merged.back().count;
            continue;
        }
        merged.push_back(l);
    }
    for (Level& l : merged) l.level /= l.count, l.exposure /= l.count;
    // Each channel's sigma at those levels, linear in its own (mean, sigma)
    // points (extended along the end segments, never below the nearest point's half).
    for (std::size_t c = 0; c < 3; ++c) {
        std::vector<std::pair<double, double>> pts;
        for (const NoiseSample& s : samples)
            if (std::isfinite(s.mean[c]) && std::isfinite(s.sigma[c]) && s.sigma[c] > 0.0) pts.emplace_back(s.mean[c], s.sigma[c]);
        std::sort(pts.begin(), pts.end());
        std::vector<std::pair<double, double>> uniq; // equal means averaged
        for (const auto& p : pts) {
            if (!uniq.empty() && p.first - uniq.back().first < 1e-9) {
                uniq.back().second = 0.5 * (uniq.back().second + p.second);
                continue;
            }
            uniq.push_back(p);
        }
        auto at = [&](double v) {
            if (uniq.size() == 1) return uniq[0].second;
            std::size_t i = 1;
            while (i + 1 < uniq.size() && uniq[i].first < v) ++i;
            const auto& [x0, y0] = uniq[i - 1];
            const auto& [x1, y1] = uniq[i];
            const double y = y0 + (v - x0) * (y1 - y0) / (x1 - x0);
            const double nearest = v < x0 ? y0 : (v > x1 ? y1 : std::min(y0, y1));
            return std::max(y, 0.5 * nearest);
        };
        // Stored to 0.001 code (the measurement's own uncertainty is ~1%).
        auto& sig = curve.sigma[c];
        for (const Level& l : merged)
            sig.push_back(uniq.empty() ? 0.0f : static_cast<float>(std::round(1000.0 * at(l.level)) / 1000.0));
    }
    for (const Level& l : merged) {
        curve.level.push_back(static_cast<float>(std::round(100.0 * l.level) / 100.0)); // to 0.01 code
        if (exposure_ms) exposure_ms->push_back(l.exposure);
    }
    // The PoolingRatios: per channel the mean of the samples' whose channels are all at code 20 or more (the
    // difference is clipped at 0 below; all samples where none is), to 0.001.
    Vec3d sum[3] = {};
    int used = 0;
    auto accumulate = [&](bool only_bright) {
        for (const NoiseSample& s : samples) {
            if (only_bright && std::min({s.mean[0], s.mean[1], s.mean[2]}) < 20.0) continue;
            const Vec3d* const r[3] = {&s.sharp_ratio, &s.line_ratio, &s.diagonal_ratio};
            bool ok = true;
            for (const Vec3d* v : r)
                for (double x : *v) ok = ok && std::isfinite(x) && x > 0.0;
            if (!ok) continue;
            for (std::size_t k = 0; k < 3; ++k)
                for (std::size_t c = 0; c < 3; ++c) sum[k][c] += (*r[k])[c];
            ++used;
        }
    };
    accumulate(true);
    if (used == 0) accumulate(false);
    if (used > 0) {
        const auto dst = curve.pooling.fields();
        for (std::size_t k = 0; k < 3; ++k)
            for (std::size_t c = 0; c < 3; ++c)
                (*dst[k])[c] = static_cast<float>(std::clamp(std::round(1000.0 * sum[k][c] / used) / 1000.0,
                                                             static_cast<double>(PoolingRatios::kMin),
                                                             static_cast<double>(PoolingRatios::kMax)));
        curve.pooling = curve.pooling.snapped();
    }
    return curve;
}

double CameraTone::decode(double code) const {
    sim::SensorModel m;
    m.tone = curve;
    m.gamma = gamma;
    m.black_level_dn = black_level_dn;
    return m.decode(code);
}

std::array<double, 256> CameraTone::decode_table() const {
    std::array<double, 256> t{};
    for (std::size_t v = 0; v < t.size(); ++v) t[v] = decode(static_cast<double>(v));
    return t;
}

std::string CameraTone::name() const {
    if (curve == sim::ToneCurve::Gamma) return "gamma:" + fmt(gamma, 2);
    return sim::tone_curve_name(curve);
}

bool CameraTone::parse(std::string_view text, CameraTone& out) {
    CameraTone t;
    if (text.rfind("gamma:", 0) == 0) {
        double g = 0.0;
        if (!parse_double(std::string(text.substr(6)), g) || g < 0.1 || g > 10.0) return false;
        t.curve = sim::ToneCurve::Gamma;
        t.gamma = g;
    } else if (!sim::parse_tone_curve(text, t.curve)) {
        return false;
    }
    out = t;
    return true;
}

std::string run_calibration(CalibrationRig& rig, const CalibrationOptions& options, const ProgressFn& progress,
                            CalibrationResult& result, const std::atomic<bool>* cancel) {
    result = CalibrationResult{};
    Runner r(rig, options, progress, cancel, result);
    return r.run();
}

std::string parse_calibration_options(const std::vector<std::string>& words, CalibrationOptions& out) {
    CalibrationOptions o = out;
    for (const std::string& w : words) {
        const auto eq = w.find('=');
        if (eq == std::string::npos || eq == 0)
            return "calibrate: expected key=value, got '" + w + "' (see 'help calibrate')";
        const std::string key = w.substr(0, eq), val = w.substr(eq + 1);
        auto number = [&](double& dst, double lo, double hi) -> std::string {
            double v = 0.0;
            if (!parse_double(val, v) || v < lo || v > hi)
                return "calibrate: " + key + " must be a number in " + fmt(lo, 3) + ".." + fmt(hi, 3) + ", got '" + val + "'";
            dst = v;
            return {};
        };
        std::string err;
        if (key == "roi") {
            std::array<int, 4> r{};
            std::size_t start = 0;
            int count = 0;
            bool ok = true;
            while (ok && count < 4) {
                const auto comma = val.find(',', start);
                const std::string part = val.substr(start, comma == std::string::npos ? std::string::npos : comma - start);
                ok = parse_int(part, r[static_cast<std::size_t>(count)]) && r[static_cast<std::size_t>(count)] >= 0;
                ++count;
                if (comma == std::string::npos) break;
                start = comma + 1;
            }
            if (!ok || count != 4 || val.find(',', start) != std::string::npos || r[2] <= 0 || r[3] <= 0)
                return "calibrate: roi must be X,Y,W,H (pixels, W and H > 0), got '" + val + "'";
            o.roi = r;
        } else if (key == "levels") {
            int v = 0;
            if (!parse_int(val, v) || v < 2 || v > 64) return "calibrate: levels must be an integer in 2..64, got '" + val + "'";
            o.levels = v;
        } else if (key == "min-duty") {
            err = number(o.min_duty, 0.01, 0.99);
        } else if (key == "max-duty") {
            err = number(o.max_duty, 0.05, 1.0);
        } else if (key == "exposure-ms") {
            err = number(o.exposure_ms, 0.0, 10000.0);
        } else if (key == "max-residual") {
            err = number(o.max_residual, 0.0, 1.0);
        } else if (key == "max-hue-error") {
            err = number(o.max_hue_error_deg, 0.0, 180.0);
        } else if (key == "mode") {
            if (val == "per-led") o.per_led = true;
            else if (val == "shared") o.per_led = false;
            else return "calibrate: mode must be per-led or shared, got '" + val + "'";
        } else if (key == "tone") {
            CameraTone t;
            if (val == "auto") o.tone.reset();
            else if (CameraTone::parse(val, t)) o.tone = t;
            else return "calibrate: tone must be auto, srgb, linear, gamma or gamma:G (G in 0.1..10), got '" + val + "'";
        } else if (key == "noise") {
            if (val == "on") o.measure_noise = true;
            else if (val == "off") o.measure_noise = false;
            else return "calibrate: noise must be on or off, got '" + val + "'";
        } else if (key == "naive") {
            if (val == "on") o.measure_naive = true;
            else if (val == "off") o.measure_naive = false;
            else return "calibrate: naive must be on or off, got '" + val + "'";
        } else {
            return "calibrate: unknown option '" + key +
                   "' (roi, levels, min-duty, max-duty, exposure-ms, mode, max-residual, max-hue-error, naive, tone, noise)";
        }
        if (!err.empty()) return err;
    }
    if (o.min_duty >= o.max_duty) return "calibrate: min-duty must be below max-duty";
    out = o;
    return {};
}

} // namespace rfcam::calib
