// SPDX-License-Identifier: MIT
// The sensor as a camera delivers it: tone curve, auto exposure raising the
// gain, temporal noise matching its model, PRNU fixed between frames, and
// the default noise curve the extractor falls back to.
#include "card_scene.hpp"

#include "rfcam/rig/capture.hpp"
#include "rfcam/rig/patterns.hpp"

#include <algorithm>
#include <cmath>
#include <doctest/doctest.h>

using namespace rfcam;
using namespace rfcam::sim;

namespace {

/// A flat gray card filling the frame (no shadows, no edges).
Scene flat(int w, int h, float albedo) { return test::card_scene(w, h, 0, w - 1, 0, h - 1, 500.0f, 600.0f, albedo); }

struct Stats {
    double mean = 0, sigma = 0;
};

/// Mean and temporal sigma of channel c over the frame's centre, from two
/// frames of the same duty: var(f1 - f2) / 2 (fixed patterns cancel).
Stats temporal(const ColorImage& a, const ColorImage& b, int c) {
    double s = 0, d = 0, d2 = 0;
    int n = 0;
    for (int y = a.height / 4; y < 3 * a.height / 4; ++y)
        for (int x = a.width / 4; x < 3 * a.width / 4; ++x) {
            const std::size_t i = (static_cast<std::size_t>(y) * a.width + x) * 3 + c;
            const double p = a.pixels[i], q = b.pixels[i];
            s += p + q, d += p - q, d2 += (p - q) * (p - q), ++n;
        }
    const double md = d / n;
    return {s / (2.0 * n), std::sqrt((d2 / n - md * md) / 2.0)};
}

/// Two all-white frames of the rig, with different noise draws.
void white_pair(VirtualRig& rig, const RingModel& ring, ColorImage& a, ColorImage& b) {
    const auto duty = duty_white(ring.rig);
    FrameRequest r;
    r.duty = duty;
    r.noise_seed = 11;
    REQUIRE(rig.render(r, a).empty());
    r.noise_seed = 12;
    REQUIRE(rig.render(r, b).empty());
}

/// A fixed exposure, no blur, no PRNU: a sensor whose frames differ only by their temporal noise.
SensorModel fixed_sensor(double exposure_ms) {
    SensorModel s;
    s.auto_exposure = false;
    s.exposure_ms = exposure_ms;
    s.blur_sigma_px = 0.0;
    s.prnu = 0.0;
    return s;
}

/// No ambient light: only the ring lights the card.
LightModel ring_only() {
    LightModel l;
    l.ambient_per_ms = {0.0, 0.0, 0.0};
    return l;
}

} // namespace

TEST_CASE("tone curves: encode and decode invert each other - sRGB is the default") {
    SensorModel s;
    CHECK(s.tone == ToneCurve::Srgb);
    for (ToneCurve t : {ToneCurve::Linear, ToneCurve::Gamma, ToneCurve::Srgb}) {
        s.tone = t;
        for (double x : {0.0, 0.001, 0.01, 0.2, 0.5, 1.0}) CHECK(s.decode(s.encode(x)) == doctest::Approx(x).epsilon(1e-9));
    }
    s.tone = ToneCurve::Srgb;
    CHECK(s.encode(0.5) == doctest::Approx(255.0 * 0.735357).epsilon(1e-5)); // sRGB of 0.5
    ToneCurve t;
    CHECK(parse_tone_curve("gamma", t));
    CHECK(t == ToneCurve::Gamma);
    CHECK_FALSE(parse_tone_curve("log", t));
}

TEST_CASE("auto exposure raises the analog gain when the exposure is capped") {
    const Scene s = flat(64, 48, 0.5f);
    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    SensorModel sensor;
    REQUIRE(rig.setup(s, ring, LightModel{}, sensor).empty());
    const double e1 = rig.exposure_ms();
    CHECK(rig.analog_gain() == 1.0);
    sensor.ae_max_exposure_ms = e1 / 4.0;
    REQUIRE(rig.setup(s, ring, LightModel{}, sensor).empty());
    CHECK(rig.analog_gain() == doctest::Approx(4.0));
    CHECK(rig.exposure_ms() == doctest::Approx(e1 / 4.0));
    sensor.ae_max_gain = 2.0; // the gain's limit holds
    REQUIRE(rig.setup(s, ring, LightModel{}, sensor).empty());
    CHECK(rig.analog_gain() == doctest::Approx(2.0));
}

TEST_CASE("low-light variants: 1/g of the light, gain g, same exposure") {
    for (double g : {4.0, 8.0}) {
        SimConfig c = default_config("shapes", 1);
        c.scene.width = 160, c.scene.height = 120, c.scene.size_given = true;
        CaptureSet full, dim;
        REQUIRE(render_capture_set(c, full, {false, false, false}).empty());
        c.low_light_gain = g;
        REQUIRE(render_capture_set(c, dim, {false, false, false}).empty());
        CHECK(dim.analog_gain == doctest::Approx(g * full.analog_gain));
        CHECK(dim.exposure_ms == doctest::Approx(full.exposure_ms));
        // The same mean picture, noisier.
        CHECK(dim.noise.sigma[1][5] > 1.8 * full.noise.sigma[1][5]);
        double sf = 0, sd = 0;
        for (std::size_t i = 0; i < full.m1.pixels.size(); ++i) sf += full.m1.pixels[i], sd += dim.m1.pixels[i];
        CHECK(sd == doctest::Approx(sf).epsilon(0.02));
    }
}

TEST_CASE("the single flashes: N/2 times M1's light, exposure up to the sensor's longest, then gain") {
    const int n = 8;
    SimConfig c = default_config("shapes", 1, n);
    c.scene.width = 160, c.scene.height = 120, c.scene.size_given = true;
    c.light.ambient_per_ms = {0.0, 0.0, 0.0};
    c.sensor.noise = false; // the mean picture only
    const double power = c.light.led_power_per_ms;
    c.light.led_power_per_ms = 3.0 * power;
    CaptureSet a;
    REQUIRE(render_capture_set(c, a, {true, true, false}).empty());
    // A bright scene: the flashes' exposure fits in a frame at M1's gain.
    REQUIRE(a.exposure_ms * n / 2 < c.sensor.ae_max_exposure_ms);
    CHECK(a.flash_exposure_ms == doctest::Approx(a.exposure_ms * n / 2));
    CHECK(a.flash_analog_gain == a.analog_gain);
    // The same scene with a third of the light: M1 still fits in a frame
    // (its exposure is 3x), its flashes do not, and the gain makes up the rest.
    c.light.led_power_per_ms = power;
    CaptureSet d;
    REQUIRE(render_capture_set(c, d, {true, true, false}).empty());
    CHECK(d.exposure_ms == doctest::Approx(3.0 * a.exposure_ms).epsilon(0.01));
    CHECK(d.analog_gain == 1.0);
    REQUIRE(d.exposure_ms * n / 2 > c.sensor.ae_max_exposure_ms);
    CHECK(d.flash_exposure_ms == doctest::Approx(c.sensor.ae_max_exposure_ms));
    CHECK(d.flash_analog_gain == doctest::Approx(d.exposure_ms * n / 2 / c.sensor.ae_max_exposure_ms));
    // Either way each flash carries as much light as the white frame (one
    // LED at full white, N/2 times as long), as the conventional method's
    // ratio images need.
    for (const CaptureSet* s : {&a, &d}) {
        double wsum = 0;
        for (std::uint8_t v : s->white.pixels) wsum += v;
        for (const ColorImage& im : s->flashes) {
            double f = 0;
            for (std::uint8_t v : im.pixels) f += v;
            CHECK(f == doctest::Approx(wsum).epsilon(0.03));
        }
    }
    // The gain's own limit holds: beyond it the flashes are darker.
    c.sensor.ae_max_gain = 1.0;
    CaptureSet e;
    REQUIRE(render_capture_set(c, e, {false, false, false}).empty());
    CHECK(e.flash_analog_gain == 1.0);
    CHECK(e.flash_exposure_ms == doctest::Approx(c.sensor.ae_max_exposure_ms));
}

TEST_CASE("pairs: M1 and M2 the mean of K frames, with the averaged curve, and round-tripped in scene.toml") {
    SimConfig c = default_config("shapes", 1);
    c.scene.width = 160, c.scene.height = 120, c.scene.size_given = true;
    c.sensor.prnu = 0.0; // a fixed pattern is in every frame alike: only the temporal noise averages out
    const CaptureOptions pair_only{false, false, false};
    CaptureSet clean, one, four;
    c.sensor.noise = false;
    REQUIRE(render_capture_set(c, clean, pair_only).empty());
    c.sensor.noise = true;
    REQUIRE(render_capture_set(c, one, pair_only).empty());
    c.pairs = 4;
    REQUIRE(render_capture_set(c, four, pair_only).empty());
    // The noise: RMS from the noise-free picture, over pixels away from clipping.
    auto rms = [&](const ColorImage& im) {
        double s = 0;
        int n = 0;
        for (std::size_t i = 0; i < im.pixels.size(); ++i)
            if (clean.m1.pixels[i] > 20 && clean.m1.pixels[i] < 235) {
                const double d = double(im.pixels[i]) - clean.m1.pixels[i];
                s += d * d, ++n;
            }
        return std::sqrt(s / n);
    };
    const double r1 = rms(one.m1), r4 = rms(four.m1);
    CAPTURE(r1);
    CAPTURE(r4);
    CHECK(r4 < 0.6 * r1);
    CHECK(r4 > 0.4 * r1);
    CHECK(four.noise.sigma[1][5] == doctest::Approx(one.noise.averaged(4).sigma[1][5]));
    // Written and read back; out of range is refused.
    SimConfig back;
    REQUIRE(parse_config_toml(config_to_toml(c, nullptr), "scene.toml", back).empty());
    CHECK(back.pairs == 4);
    c.pairs = 0;
    CHECK(render_capture_set(c, four, pair_only).find("pairs must be in 1..256") != std::string::npos);
}

TEST_CASE("temporal noise of rendered frames matches the sensor's noise curve within 10%") {
    const RingModel ring = RingModel::regular(8);
    for (double gain : {1.0, 8.0}) {
        for (float albedo : {0.05f, 0.2f, 0.7f}) {
            CAPTURE(gain);
            CAPTURE(albedo);
            SensorModel sensor;
            sensor.auto_exposure = false;
            sensor.analog_gain = gain;
            sensor.exposure_ms = 12.0 / gain;
            sensor.blur_sigma_px = 0.0;
            LightModel light;
            light.ambient_per_ms = {0.0, 0.0, 0.0};
            VirtualRig rig;
            REQUIRE(rig.setup(flat(160, 120, albedo), ring, light, sensor).empty());
            ColorImage a, b;
            white_pair(rig, ring, a, b);
            for (int c = 0; c < 3; ++c) {
                const Stats st = temporal(a, b, c);
                if (st.mean < 12.0 || st.mean > 245.0) continue; // clipped at 0 or 255
                const double want = sensor.noise_sigma(st.mean, gain, sensor.exposure_ms);
                CAPTURE(st.mean);
                CHECK(st.sigma == doctest::Approx(want).epsilon(0.10));
            }
        }
    }
}

TEST_CASE("PRNU is a fixed pattern: the same in every frame, different from pixel to pixel") {
    SensorModel sensor;
    sensor.prnu = 0.05;
    sensor.blur_sigma_px = 0.0;
    sensor.noise = false; // only the fixed pattern differs from pixel to pixel
    const RingModel ring = RingModel::regular(8);
    VirtualRig rig;
    REQUIRE(rig.setup(flat(64, 48, 0.4f), ring, LightModel{}, sensor).empty());
    ColorImage a, b;
    white_pair(rig, ring, a, b);
    CHECK(a.pixels == b.pixels);
    int distinct = 0;
    for (std::size_t i = 3; i < a.pixels.size(); i += 3) distinct += a.pixels[i] != a.pixels[0];
    CHECK(distinct > 100);
}

TEST_CASE("the extractor's fallback noise curve is the default sensor's at gain 1") {
    const SensorModel sensor;
    const NoiseCurve want = sensor.noise_curve(default_noise_levels(), 1.0, 12.0);
    const NoiseCurve got = NoiseCurve::default_sensor();
    REQUIRE(got.validate().empty());
    REQUIRE(got.level == want.level);
    for (int c = 0; c < 3; ++c)
        for (std::size_t i = 0; i < got.level.size(); ++i)
            CHECK(got.sigma[static_cast<std::size_t>(c)][i] == doctest::Approx(want.sigma[static_cast<std::size_t>(c)][i]).epsilon(0.01));
    // The quadratic the extractor evaluates stays near the curve where it matters.
    const NoiseModel m = NoiseModel::fit(got);
    CHECK(m.max_relative_error(got) < 0.35);
}

TEST_CASE("scene.toml keeps the new sensor keys - old files without tone_curve read gamma") {
    SimConfig c = default_config("box", 3);
    c.sensor.tone = ToneCurve::Gamma;
    c.sensor.gamma = 1.8;
    c.sensor.prnu = 0.02;
    c.sensor.dark_current_e_per_s = 5.0;
    c.sensor.adc_bits = 12;
    c.sensor.ae_max_exposure_ms = 20.0;
    c.low_light_gain = 4.0;
    SimConfig r;
    REQUIRE(parse_config_toml(config_to_toml(c, nullptr), "scene.toml", r).empty());
    CHECK(r.sensor.tone == ToneCurve::Gamma);
    CHECK(r.sensor.gamma == 1.8);
    CHECK(r.sensor.prnu == doctest::Approx(0.02));
    CHECK(r.sensor.dark_current_e_per_s == 5.0);
    CHECK(r.sensor.adc_bits == 12);
    CHECK(r.sensor.ae_max_exposure_ms == 20.0);
    CHECK(r.low_light_gain == 4.0);
    SimConfig old;
    REQUIRE(parse_config_toml("[scene]\nname = \"box\"\n[sensor]\ngamma = 1.0\n", "old.toml", old).empty());
    CHECK(old.sensor.tone == ToneCurve::Linear);
    const std::string err = parse_config_toml("[sensor]\ntone_curve = \"log\"\n", "bad.toml", old);
    CHECK(err.find("bad.toml: sensor.tone_curve") != std::string::npos);
}

TEST_CASE("the demosaic's pooled noise factors follow from its taps and the extractor's pooling") {
    // Bilinear RGGB and (1 2 1) x (1 2 1) / 16, averaged over the mosaic's four phases.
    CHECK(rfcam::sim::SensorModel::demosaic_pooled_factor(1) == doctest::Approx(205.0 / 144.0).epsilon(1e-12));
    CHECK(rfcam::sim::SensorModel::demosaic_pooled_factor(0) == doctest::Approx(1225.0 / 576.0).epsilon(1e-12));
    CHECK(rfcam::sim::SensorModel::demosaic_pooled_factor(2) == doctest::Approx(1225.0 / 576.0).epsilon(1e-12));
    rfcam::sim::SensorModel s;
    s.demosaic = true;
    const double white = [&] { rfcam::sim::SensorModel w = s; w.demosaic = false; return w.noise_sigma(120.0, 2.0, 10.0, 1); }();
    // The 8-bit output's own quantization (1/12 code^2) is not shared by the demosaic.
    const double g = s.noise_sigma(120.0, 2.0, 10.0, 1);
    CHECK(g * g - 1.0 / 12.0 == doctest::Approx((white * white - 1.0 / 12.0) * 205.0 / 144.0).epsilon(1e-9));
}

TEST_CASE("the ISP's colour processing: the signal kept, the raw channels' noise raised by the gains and mixed by the matrix") {
    const RingModel ring = RingModel::regular(8);
    const SensorModel plain = fixed_sensor(12.0);
    const LightModel light = ring_only();
    CHECK(plain.plain_colour());
    for (bool matrix : {true, false}) {
        CAPTURE(matrix);
        const SensorModel isp = plain.with_imx296_isp(matrix);
        CHECK_FALSE(isp.plain_colour());
        CHECK(isp.validate().empty());
        // Without noise the output is the plain sensor's, to the ADC's rounding.
        SensorModel quiet = plain, quiet_isp = isp;
        quiet.noise = quiet_isp.noise = false;
        VirtualRig a, b;
        REQUIRE(a.setup(flat(96, 72, 0.4f), ring, light, quiet).empty());
        REQUIRE(b.setup(flat(96, 72, 0.4f), ring, light, quiet_isp).empty());
        ColorImage fa, fb, unused;
        white_pair(a, ring, fa, unused);
        white_pair(b, ring, fb, unused);
        int worst = 0;
        for (std::size_t i = 0; i < fa.pixels.size(); ++i) worst = std::max(worst, std::abs(fa.pixels[i] - fb.pixels[i]));
        CHECK(worst <= 1);
        // With noise: each channel's temporal sigma is noise_sigma(code, channel) of a grey surface.
        VirtualRig r;
        REQUIRE(r.setup(flat(160, 120, 0.4f), ring, light, isp).empty());
        ColorImage f1, f2;
        white_pair(r, ring, f1, f2);
        double sigma[3];
        for (int c = 0; c < 3; ++c) {
            const Stats st = temporal(f1, f2, c);
            CAPTURE(c);
            CAPTURE(st.mean);
            REQUIRE(st.mean > 20.0);
            REQUIRE(st.mean < 240.0);
            sigma[c] = st.sigma;
            CHECK(st.sigma == doctest::Approx(isp.noise_sigma(st.mean, 1.0, 12.0, c)).epsilon(0.10));
            // Against the plain sensor's at the same code: with the matrix every channel's is raised (R by
            // the most: its gain of 3.39 and the matrix's 2.05); the gains alone raise R's (sqrt 3.39) and
            // B's (sqrt 1.63) and leave G's.
            const double ratio = st.sigma / plain.noise_sigma(st.mean, 1.0, 12.0, c);
            if (matrix) CHECK(ratio > 1.6);
            else if (c == 1) CHECK(ratio == doctest::Approx(1.0).epsilon(0.1));
            else CHECK(ratio > (c == 0 ? 1.5 : 1.15));
        }
        CHECK(sigma[0] > sigma[1]);
        // The matrix's negative terms make the output channels' noise anti-correlated; the gains alone do not.
        double cov = 0.0, v0 = 0.0, v1 = 0.0;
        for (std::size_t i = 0; i < f1.pixels.size(); i += 3) {
            const double d0 = f1.pixels[i] - f2.pixels[i], d1 = f1.pixels[i + 1] - f2.pixels[i + 1];
            cov += d0 * d1, v0 += d0 * d0, v1 += d1 * d1;
        }
        const double corr = cov / std::sqrt(v0 * v1);
        if (matrix) CHECK(corr < -0.2);
        else CHECK(std::abs(corr) < 0.05);
    }
}

TEST_CASE("the ISP's colour processing: scene.toml round trip, --isp modes and bad values") {
    SimConfig c;
    c.sensor = c.sensor.with_imx296_isp();
    SimConfig back;
    REQUIRE(parse_config_toml(config_to_toml(c, nullptr), "scene.toml", back) == "");
    CHECK(back.sensor.white_balance == c.sensor.white_balance);
    CHECK(back.sensor.ccm == c.sensor.ccm);
    CHECK(back.sensor.colour_response == c.sensor.colour_response);
    SensorModel s;
    CHECK(apply_isp_colour("none", s).empty());
    CHECK(s.plain_colour());
    CHECK(apply_isp_colour("imx296-identity", s).empty());
    CHECK(s.white_balance[0] == 3.39);
    CHECK(s.ccm[0][1] == 0.0);
    CHECK(apply_isp_colour("imx296", s).empty());
    CHECK(s.ccm[0][1] == -0.748);
    CHECK(s.colour_response == s.with_imx296_isp(false).colour_response);
    SensorModel f;
    CHECK(apply_isp_colour("imx296-filters", f).empty());
    CHECK(f.white_balance[0] == 1.0);
    CHECK(f.ccm == SensorModel{}.ccm);
    CHECK(f.colour_response[0][0] == doctest::Approx(0.5428).epsilon(1e-3));
    CHECK_FALSE(f.plain_colour());
    CHECK(apply_isp_colour("vivid", s).find(
              "unknown ISP colour mode 'vivid' (none, imx296, imx296-identity or imx296-filters)") == 0);
    // A scene.toml from before colour_response: its ccm was a tuned camera's, so the response is its inverse.
    SimConfig old;
    REQUIRE(parse_config_toml("[sensor]\nccm = [[2.046, -0.748, -0.298], [-0.363, 1.990, -0.627], [-0.093, -0.465, 1.559]]\n",
                              "old.toml", old) == "");
    for (int r = 0; r < 3; ++r)
        for (int k = 0; k < 3; ++k)
            CHECK(old.sensor.colour_response[r][k] == doctest::Approx(c.sensor.colour_response[r][k]).epsilon(1e-9));
    CHECK(parse_config_toml("[sensor]\ncolour_response = [[1, 0, 0], [0, 1, 0], [0, 0, 9]]\n", "bad.toml", back)
              .find("bad.toml: sensor.colour_response") == 0);
    SensorModel bad;
    bad.ccm = {{{1, 1, 0}, {1, 1, 0}, {0, 0, 1}}};
    CHECK(bad.validate().find("ccm must be invertible") != std::string::npos);
    // An old file's singular ccm: the error names that file.
    CHECK(parse_config_toml("[sensor]\nccm = [[1, 1, 0], [1, 1, 0], [0, 0, 1]]\n", "old.toml", back) ==
          "old.toml: [sensor] ccm must be invertible (|determinant| > 0.001)");
    bad = SensorModel{};
    bad.white_balance[2] = 0.0;
    CHECK(bad.validate().find("white_balance") != std::string::npos);
    CHECK(parse_config_toml("[sensor]\nccm = [[1, 0], [0, 1]]\n", "bad.toml", back).find("bad.toml: sensor.ccm: must be 3 rows of 3 numbers") == 0);
    CHECK(parse_config_toml("[sensor]\nwhite_balance = [1, 1, 100]\n", "bad.toml", back).find("bad.toml: sensor.white_balance") == 0);
}

TEST_CASE("the sensor's colour filters: the identity matrix gives the white-balanced raw, and unmixing the tuned camera's frame gives it too") {
    // One LED alone on a grey card: a saturated colour. Noise off, so the frames differ only by the colour processing.
    const RingModel ring = RingModel::regular(8);
    SensorModel plain = fixed_sensor(40.0);
    plain.noise = false;
    const LightModel light = ring_only();
    const SensorModel tuned = plain.with_imx296_isp(true), identity = plain.with_imx296_isp(false);
    ColorImage f_plain, f_tuned, f_identity;
    for (auto [model, out] : {std::pair<const SensorModel*, ColorImage*>{&plain, &f_plain}, {&tuned, &f_tuned}, {&identity, &f_identity}}) {
        VirtualRig rig;
        REQUIRE(rig.setup(flat(64, 48, 0.4f), ring, light, *model).empty());
        FrameRequest r;
        std::vector<float> duty = duty_m1(ring.rig); // LED 2 alone, at its M1 hue (90)
        for (std::size_t k = 0; k < duty.size(); ++k)
            if (k / 3 != 2) duty[k] = 0.0f;
        r.duty = duty;
        REQUIRE(rig.render(r, *out).empty());
    }
    const std::uint8_t* p = f_plain.at(32, 24);
    const std::uint8_t* t = f_tuned.at(32, 24);
    const std::uint8_t* i = f_identity.at(32, 24);
    CAPTURE(int(p[0]));
    CAPTURE(int(p[1]));
    CAPTURE(int(p[2]));
    CAPTURE(int(i[0]));
    CAPTURE(int(i[1]));
    CAPTURE(int(i[2]));
    REQUIRE(p[1] > 60);
    // The tuned camera gives the scene's colour back.
    for (int c = 0; c < 3; ++c) CHECK(std::abs(t[c] - p[c]) <= 1);
    // With the identity matrix: colour_response times the scene's linear colour, less saturated.
    for (int c = 0; c < 3; ++c) {
        double lin = 0.0;
        for (int k = 0; k < 3; ++k) lin += identity.colour_response[c][k] * plain.decode(p[k]);
        CHECK(std::abs(i[c] - identity.encode(lin)) <= 1.5);
    }
    CHECK(int(i[1]) - int(i[0]) < int(p[1]) - int(p[0]));
    // ColourUnmixer on the tuned camera's frame: the identity matrix's frame, to the 8-bit codes' rounding.
    ColourUnmixer u;
    REQUIRE(u.configure(tuned.camera_colour()).empty());
    ColorImage unmixed;
    u.apply(f_tuned.view(), unmixed);
    int worst = 0;
    for (std::size_t k = 0; k < unmixed.pixels.size(); ++k) worst = std::max(worst, std::abs(unmixed.pixels[k] - f_identity.pixels[k]));
    CHECK(worst <= 2);
    // And the capture set does it for every image, with the unmixed frames' noise curve.
    SimConfig cfg = default_config("box", 1);
    cfg.scene.width = 96;
    cfg.scene.height = 72;
    cfg.scene.size_given = true;
    cfg.sensor = cfg.sensor.with_imx296_isp(true);
    CaptureSet kept, taken;
    REQUIRE(render_capture_set(cfg, kept).empty());
    CaptureOptions o;
    o.unmix_colour = true;
    REQUIRE(render_capture_set(cfg, taken, o).empty());
    CHECK_FALSE(kept.unmixed);
    CHECK(taken.unmixed);
    SimConfig id = cfg;
    id.sensor = default_config("box", 1).sensor.with_imx296_isp(false);
    CaptureSet raw;
    REQUIRE(render_capture_set(id, raw).empty());
    for (int c = 0; c < 3; ++c)
        for (std::size_t l = 0; l < raw.noise.level.size(); ++l)
            CHECK(taken.noise.sigma[c][l] == doctest::Approx(raw.noise.sigma[c][l]).epsilon(1e-6));
    CHECK(kept.noise.sigma[0][6] > 1.3 * taken.noise.sigma[0][6]);
    REQUIRE(taken.flashes.size() == 8);
    ColorImage again;
    u.apply(kept.flashes[3].view(), again);
    CHECK(again.pixels == taken.flashes[3].pixels);
}

TEST_CASE("ring_chroma: 1 for the plain sensor and the tuned camera, the filters' overlap for the raw channels") {
    const RingModel ring = RingModel::regular(8);
    SensorModel plain;
    CHECK(ring_chroma(ring, plain) == doctest::Approx(1.0).epsilon(1e-9));
    CHECK(ring_chroma(ring, plain.with_imx296_isp(true)) == doctest::Approx(1.0).epsilon(1e-6));
    const double raw = ring_chroma(ring, plain.with_imx296_isp(false));
    CHECK(raw == doctest::Approx(0.447).epsilon(0.01));
    SensorModel filters;
    REQUIRE(apply_isp_colour("imx296-filters", filters).empty());
    CHECK(ring_chroma(ring, filters) == doctest::Approx(raw).epsilon(1e-9)); // the gains cancel
    // LEDs whose channels cross-talk are seen less saturated too.
    RingModel leaky = ring;
    leaky.randomize_response(0.3, 7);
    CHECK(ring_chroma(leaky, plain) < 1.0);
}
