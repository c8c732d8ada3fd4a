// SPDX-License-Identifier: MIT
// The virtual rig's renderer: per-LED irradiance maps once, then cheap frames.
#include "rfcam/rig/renderer.hpp"

#include "rfcam/rig/ground_truth.hpp"
#include "rfcam/rig/patterns.hpp"
#include "rfcam/pipeline/colour_matrix.hpp"
#include "rfcam/pipeline/hsv.hpp"
#include "sim_math.hpp"

#include <algorithm>
#include <cmath>

namespace rfcam::sim {

namespace {

bool finite_in(double v, double lo, double hi) { return std::isfinite(v) && v >= lo && v <= hi; }

/// Counter-based standard normal (approximately): the sum of four 16-bit
/// uniforms of one 64-bit hash (Irwin-Hall), scaled to unit variance. Cheap
/// enough for every channel of every pixel; tails end at 3.46 sigma.
inline float gauss(std::uint64_t key, std::uint64_t counter) {
    const std::uint64_t h = mix64(key ^ (counter * 0xD1B54A32D192ED03ull));
    const std::uint64_t s = (h & 0xFFFFu) + ((h >> 16) & 0xFFFFu) + ((h >> 32) & 0xFFFFu) + (h >> 48);
    constexpr float kScale = 1.7320508f / 65536.0f;
    return (static_cast<float>(static_cast<std::int64_t>(s) - 131070)) * kScale;
}

/// The sRGB transfer function and its inverse on [0, 1].
double srgb_slope(double x) { return x <= 0.0031308 ? 12.92 : 1.055 / 2.4 * std::pow(x, 1.0 / 2.4 - 1.0); }

/// A fixed-pattern standard normal per (pixel, channel): PRNU is the same in every frame.
inline float fixed_gauss(std::uint64_t counter) { return gauss(0x50524E55ull /* "PRNU" */, counter); }

} // namespace

double SensorModel::encode(double x) const {
    return black_level_dn + (255.0 - black_level_dn) * tone_encode(tone, gamma, std::clamp(x, 0.0, 1.0));
}

double SensorModel::encode_slope(double x) const {
    x = std::clamp(x, 1e-9, 1.0);
    double d = 1.0;
    if (tone == ToneCurve::Gamma) d = std::pow(x, 1.0 / gamma - 1.0) / gamma;
    else if (tone == ToneCurve::Srgb) d = srgb_slope(x);
    return (255.0 - black_level_dn) * d;
}

double SensorModel::decode(double code) const {
    return tone_decode(tone, gamma, std::clamp((code - black_level_dn) / (255.0 - black_level_dn), 0.0, 1.0));
}

double SensorModel::noise_sigma(double code, double gain, double exposure) const {
    return noise_sigma(code, gain, exposure, -1);
}

namespace {

/// ccm^-1 (1, 1, 1): a grey output's raw channels before the gains (all 1 where ccm's rows sum to 1).
std::array<double, 3> grey_raw(const std::array<std::array<double, 3>, 3>& ccm) {
    double det = 0.0;
    const auto inv = colour_matrix_inverse(ccm, det);
    return {inv[0][0] + inv[0][1] + inv[0][2], inv[1][0] + inv[1][1] + inv[1][2], inv[2][0] + inv[2][1] + inv[2][2]};
}

} // namespace

bool SensorModel::plain_colour() const {
    for (int c = 0; c < 3; ++c) {
        if (white_balance[static_cast<std::size_t>(c)] != 1.0) return false;
        for (int k = 0; k < 3; ++k)
            if (ccm[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)] != (c == k ? 1.0 : 0.0) ||
                colour_response[static_cast<std::size_t>(c)][static_cast<std::size_t>(k)] != (c == k ? 1.0 : 0.0))
                return false;
    }
    return true;
}

CameraColour SensorModel::camera_colour() const {
    CameraColour c;
    c.ccm = ccm;
    c.tone = tone;
    c.gamma = gamma;
    return c;
}

SensorModel SensorModel::without_matrix() const {
    SensorModel s = *this;
    s.ccm = SensorModel{}.ccm;
    return s;
}

SensorModel SensorModel::with_imx296_isp(bool matrix) const {
    SensorModel s = *this;
    s.white_balance = {3.39, 1.0, 1.63};
    const std::array<std::array<double, 3>, 3> tuning{{{2.046, -0.748, -0.298}, {-0.363, 1.990, -0.627}, {-0.093, -0.465, 1.559}}};
    double det = 0.0;
    s.colour_response = colour_matrix_inverse(tuning, det);
    s.ccm = matrix ? tuning : SensorModel{}.ccm;
    return s;
}


namespace {

/// Site of an RGGB mosaic: 0 R (even x and y), 1 G, 2 B (odd x and y).
constexpr int mosaic_site(int x, int y) { return (x & 1) + (y & 1); }

/// The bilinear demosaic's taps for channel c at pixel (x, y): the sites of
/// that channel it averages (offsets and weights), exactly as render() reads
/// them. Returns their number.
int bilinear_taps(int x, int y, int c, int dx[4], int dy[4], double wt[4]) {
    const int c0 = mosaic_site(x, y);
    auto set = [&](int n, const int (*o)[2], double w) {
        for (int i = 0; i < n; ++i) dx[i] = o[i][0], dy[i] = o[i][1], wt[i] = w;
        return n;
    };
    static constexpr int self[1][2] = {{0, 0}}, horiz[2][2] = {{-1, 0}, {1, 0}}, vert[2][2] = {{0, -1}, {0, 1}};
    static constexpr int cross[4][2] = {{-1, 0}, {1, 0}, {0, -1}, {0, 1}};
    static constexpr int diag[4][2] = {{-1, -1}, {1, -1}, {-1, 1}, {1, 1}};
    if (c == c0) return set(1, self, 1.0);
    if (c0 == 1) { // G site: R from its row's (or column's) two neighbours, B from the other pair
        const bool red_row = (y & 1) == 0;
        return (c == 0) == red_row ? set(2, horiz, 0.5) : set(2, vert, 0.5);
    }
    return c == 1 ? set(4, cross, 0.25) : set(4, diag, 0.25);
}

/// The variance of channel c after the bilinear demosaic of a sum of pixels
/// with weights w[j][i] (offsets j - 1, i - 1), in units of a site's
/// variance, averaged over the mosaic's four phases. Each site's coefficient
/// is the sum over the pixels of the weight times the demosaic tap.
double demosaic_variance(int c, const int (&w)[3][3]) {
    double total = 0.0;
    for (int py = 0; py < 2; ++py)
        for (int px = 0; px < 2; ++px) {
            double coef[5][5] = {};
            for (int j = -1; j <= 1; ++j)
                for (int i = -1; i <= 1; ++i) {
                    int dx[4], dy[4];
                    double wt[4];
                    const int n = bilinear_taps(px + i + 2, py + j + 2, c, dx, dy, wt); // + 2 keeps the phase
                    for (int t = 0; t < n; ++t) coef[j + dy[t] + 2][i + dx[t] + 2] += w[j + 1][i + 1] * wt[t];
                }
            for (const auto& row : coef)
                for (double v : row) total += v * v;
        }
    return total / 4.0;
}

/// The same over what independent pixels of a site's variance give the sum (the sum of w^2).
double demosaic_ratio(int c, const int (&w)[3][3]) {
    double w2 = 0.0;
    for (const auto& row : w)
        for (int v : row) w2 += v * v;
    return demosaic_variance(c, w) / w2;
}

} // namespace

double SensorModel::demosaic_pooled_factor(int channel) {
    static const double factor[3] = {demosaic_ratio(0, kLightEstimateWeights[kBroadPooling]),
                                     demosaic_ratio(1, kLightEstimateWeights[kBroadPooling]),
                                     demosaic_ratio(2, kLightEstimateWeights[kBroadPooling])};
    return factor[std::clamp(channel, 0, 2)];
}

PoolingRatios SensorModel::demosaic_pooling_ratios() {
    static const PoolingRatios r = [] {
        PoolingRatios out;
        for (int c = 0; c < 3; ++c) {
            const double broad = demosaic_ratio(c, kLightEstimateWeights[kBroadPooling]);
            const std::size_t k = static_cast<std::size_t>(c);
            out.sharp[k] = static_cast<float>(demosaic_ratio(c, kLightEstimateWeights[kSharpPooling]) / broad);
            out.line[k] = static_cast<float>(demosaic_ratio(c, kLightEstimateWeights[kRowLine]) / broad);
            out.diagonal[k] = static_cast<float>(demosaic_ratio(c, kLightEstimateWeights[kDownLine]) / broad);
        }
        return out;
    }();
    return r;
}

double SensorModel::noise_sigma(double code, double gain, double exposure, int channel) const {
    const double x = decode(code);
    const double per_e = gain / full_well_e; // linear signal per electron
    const double dark = dark_current_e_per_s * exposure * 1e-3;
    // A raw channel's variance at linear signal xr (one photosite).
    auto raw_var = [&](double xr) {
        const double e = xr / per_e;
        double v = noise ? (e + dark + read_noise_e * read_noise_e) * per_e * per_e : 0.0;
        if (adc_bits > 0) {
            const double q = 1.0 / ((1 << adc_bits) - 1);
            v += q * q / 12.0;
        }
        return v;
    };
    double var_x = 0.0;
    if (channel < 0 || plain_colour()) {
        var_x = raw_var(x);
        // Bilinear demosaic of RGGB: the noise the extractor sees is that of its 3x3 pooling over the pooling's
        // gain for independent pixels (NoiseCurve): a site's variance times 1.4236 for G and 2.1267 for R and B,
        // though each pixel's own variance is only 0.625 and 0.5625 of a site's.
        if (demosaic && channel >= 0) var_x *= demosaic_pooled_factor(channel);
    } else {
        // A grey surface: every output channel at x, raw channel k at (ccm^-1 (x, x, x))_k / gain_k (x / gain_k
        // where ccm's rows sum to 1); output channel c mixes them by ccm[c][k] gain_k.
        const std::size_t c = static_cast<std::size_t>(std::clamp(channel, 0, 2));
        const auto grey = grey_raw(ccm);
        for (std::size_t k = 0; k < 3; ++k) {
            const double m = ccm[c][k] * white_balance[k];
            double v = raw_var(std::max(0.0, grey[k] * x / white_balance[k])) * m * m;
            if (demosaic) v *= demosaic_pooled_factor(static_cast<int>(k));
            var_x += v;
        }
    }
    const double slope = encode_slope(x);
    return std::sqrt(slope * slope * var_x + 1.0 / 12.0);
}

NoiseCurve SensorModel::noise_curve(const std::vector<float>& levels, double gain, double exposure) const {
    NoiseCurve c;
    c.level = levels;
    c.analog_gain = gain;
    if (demosaic) c.pooling = demosaic_pooling_ratios();
    if (demosaic && !plain_colour()) {
        // Each output channel mixes the raw channels' demosaiced noise: its ratios are theirs weighted by
        // each raw channel's share of its pooled variance (a grey surface at mid level).
        const PoolingRatios raw = c.pooling;
        const double x = decode(128.0), per_e = gain / full_well_e;
        const auto grey = grey_raw(ccm);
        for (std::size_t o = 0; o < 3; ++o) {
            double a[3], total = 0.0;
            for (std::size_t k = 0; k < 3; ++k) {
                const double m = ccm[o][k] * white_balance[k];
                a[k] = m * m * (std::max(0.0, grey[k] * x / white_balance[k]) / per_e + read_noise_e * read_noise_e) *
                       demosaic_pooled_factor(static_cast<int>(k));
                total += a[k];
            }
            float sh = 0.0f, li = 0.0f, di = 0.0f;
            for (std::size_t k = 0; k < 3; ++k) {
                const float wk = static_cast<float>(a[k] / total);
                sh += wk * raw.sharp[k], li += wk * raw.line[k], di += wk * raw.diagonal[k];
            }
            c.pooling.sharp[o] = sh, c.pooling.line[o] = li, c.pooling.diagonal[o] = di;
        }
    }
    for (int ch = 0; ch < 3; ++ch) {
        auto& s = c.sigma[static_cast<std::size_t>(ch)];
        s.clear();
        for (float l : levels) s.push_back(static_cast<float>(noise_sigma(l, gain, exposure, ch)));
    }
    return c;
}

std::string SensorModel::validate() const {
    if (!finite_in(exposure_ms, 1e-6, 1e6) || !finite_in(analog_gain, 1e-3, 1e3) ||
        !finite_in(full_well_e, 1.0, 1e9) || !finite_in(read_noise_e, 0.0, 1e6) ||
        !finite_in(black_level_dn, 0.0, 128.0) || !finite_in(gamma, 0.1, 10.0) ||
        !finite_in(blur_sigma_px, 0.0, 10.0) || !finite_in(ae_target, 1e-3, 1.0) ||
        !finite_in(ae_percentile, 0.0, 1.0) || !finite_in(ae_max_exposure_ms, 0.0, 1e6) ||
        !finite_in(ae_max_gain, 1e-3, 1e3) || !finite_in(dark_current_e_per_s, 0.0, 1e9) ||
        !finite_in(prnu, 0.0, 0.5) || adc_bits < 0 || adc_bits > 16)
        return "sensor: a parameter is out of range (exposure_ms > 0, gain > 0, black_level_dn 0..128, "
               "gamma 0.1..10, blur_sigma_px 0..10, ae_target 0..1, ae_percentile 0..1, ae_max_exposure_ms >= 0, "
               "ae_max_gain > 0, dark_current_e_per_s >= 0, prnu 0..0.5, adc_bits 0..16)";
    for (std::size_t c = 0; c < 3; ++c) {
        if (!finite_in(white_balance[c], 0.05, 20.0)) return "sensor: white_balance gains must be in 0.05..20";
        for (double v : ccm[c])
            if (!finite_in(v, -8.0, 8.0)) return "sensor: ccm entries must be finite and in -8..8";
        for (double v : colour_response[c])
            if (!finite_in(v, -8.0, 8.0)) return "sensor: colour_response entries must be finite and in -8..8";
    }
    double det = 0.0;
    (void)colour_matrix_inverse(ccm, det);
    if (!(std::abs(det) > 1e-3)) return "sensor: ccm must be invertible (|determinant| > 0.001)";
    return {};
}

std::string apply_isp_colour(std::string_view mode, SensorModel& s) {
    if (mode == "none") return {};
    if (mode == "imx296" || mode == "imx296-identity") {
        s = s.with_imx296_isp(mode == "imx296");
        return {};
    }
    if (mode == "imx296-filters") {
        s.colour_response = s.with_imx296_isp(false).colour_response;
        return {};
    }
    return "unknown ISP colour mode '" + std::string(mode) + "' (none, imx296, imx296-identity or imx296-filters)";
}

double ring_chroma(const RingModel& ring, const SensorModel& sensor) {
    const Rig& r = ring.rig;
    const std::vector<float> d1 = duty_m1(r), d2 = duty_m2(r);
    // Linear output colour of an LED's duties: its response and, for the real camera, the filters and the
    // matrix (the gains cancel).
    auto colour = [&](const LedResponse& resp, const float* duty, bool real) {
        const std::array<float, 3> x = resp.emit(duty);
        std::array<double, 3> out{x[0], x[1], x[2]};
        if (!real) return out;
        std::array<double, 3> raw{};
        for (std::size_t k = 0; k < 3; ++k)
            for (std::size_t j = 0; j < 3; ++j) raw[k] += sensor.colour_response[k][j] * x[j];
        for (std::size_t c = 0; c < 3; ++c) {
            out[c] = 0.0;
            for (std::size_t k = 0; k < 3; ++k) out[c] += sensor.ccm[c][k] * raw[k];
        }
        return out;
    };
    auto ratio = [&](bool real) {
        const LedResponse ideal;
        std::array<double, 3> white{};
        double chroma = 0.0;
        for (int i = 0; i < r.size(); ++i) {
            const LedResponse& resp = real ? ring.response_of(i) : ideal;
            const std::array<double, 3> p = colour(resp, d1.data() + 3 * i, real), q = colour(resp, d2.data() + 3 * i, real);
            for (std::size_t c = 0; c < 3; ++c) white[c] += p[c];
            const double dr = p[0] - q[0], dg = p[1] - q[1], db = p[2] - q[2];
            chroma += std::hypot(dr - 0.5 * (dg + db), 0.8660254037844386 * (dg - db));
        }
        const double w = (white[0] + white[1] + white[2]) / 3.0;
        return w > 0.0 ? chroma / w : 0.0;
    };
    const double ideal = ratio(false);
    return ideal > 0.0 ? ratio(true) / ideal : 1.0;
}

std::vector<float> default_noise_levels() { return {2, 8, 16, 32, 64, 96, 128, 160, 192, 224, 250}; }

NoiseCurve VirtualRig::noise_curve() const {
    return sensor_.noise_curve(default_noise_levels(), gain_, exposure_ms_);
}

std::array<float, 3> LedResponse::emit(const float duty[3]) const {
    float on[3];
    for (int k = 0; k < 3; ++k) {
        const float d = std::clamp(duty[k], 0.0f, 1.0f);
        on[k] = gain[static_cast<std::size_t>(k)] * std::max(0.0f, d - offset[static_cast<std::size_t>(k)]);
    }
    std::array<float, 3> rgb{};
    for (std::size_t c = 0; c < 3; ++c)
        rgb[c] = crosstalk[c][0] * on[0] + crosstalk[c][1] * on[1] + crosstalk[c][2] * on[2];
    return rgb;
}

bool LedResponse::is_ideal() const {
    const LedResponse ideal;
    return gain == ideal.gain && offset == ideal.offset && crosstalk == ideal.crosstalk;
}

RingModel RingModel::regular(int n, double radius_mm) {
    RingModel m;
    m.rig = Rig::regular(n);
    m.radius_mm = radius_mm;
    return m;
}

RingModel RingModel::feris_rgb(double radius_mm) {
    RingModel m;
    m.rig.leds = {{0.0, 0.0}, {135.0, 120.0}, {225.0, 240.0}};
    m.radius_mm = radius_mm;
    return m;
}

void RingModel::randomize_response(double spread, std::uint64_t seed) {
    Rng rng(seed ^ 0x4C4544ull); // "LED": independent of the scene's own draws
    response.assign(rig.leds.size(), LedResponse{});
    const float s = static_cast<float>(std::clamp(spread, 0.0, 0.5));
    for (LedResponse& r : response) {
        for (std::size_t k = 0; k < 3; ++k) {
            r.gain[k] = 1.0f + s * static_cast<float>(rng.range(-1.0, 1.0));
            r.offset[k] = 0.25f * s * static_cast<float>(rng.uniform());
            for (std::size_t c = 0; c < 3; ++c)
                if (c != k) r.crosstalk[c][k] = 0.5f * s * static_cast<float>(rng.uniform());
        }
    }
}

const LedResponse& RingModel::response_of(int led) const {
    static const LedResponse kIdeal;
    return response.empty() ? kIdeal : response[static_cast<std::size_t>(led)];
}

std::string RingModel::validate() const {
    if (auto e = rig.validate(); !e.empty()) return e;
    if (!finite_in(radius_mm, 1e-3, 1e4)) return "ring radius_mm must be in 0.001..10000";
    if (!finite_in(falloff_exponent, 0.0, 100.0)) return "LED falloff_exponent must be in 0..100";
    if (!response.empty() && response.size() != rig.leds.size())
        return "ring has " + std::to_string(rig.leds.size()) + " LEDs but " + std::to_string(response.size()) +
               " LED responses";
    for (const LedResponse& r : response)
        for (std::size_t k = 0; k < 3; ++k) {
            if (!finite_in(r.gain[k], 0.0, 10.0) || !finite_in(r.offset[k], 0.0, 1.0))
                return "LED response gain must be in 0..10 and offset in 0..1";
            for (std::size_t c = 0; c < 3; ++c)
                if (!finite_in(r.crosstalk[c][k], 0.0, 10.0)) return "LED cross-talk must be in 0..10";
        }
    return {};
}

std::string VirtualRig::setup(const Scene& scene_in, const RingModel& ring, const LightModel& light,
                              const SensorModel& sensor) {
    leds_ = 0;
    if (auto e = scene_in.validate(); !e.empty()) return e;
    if (auto e = ring.validate(); !e.empty()) return e;
    if (!finite_in(light.led_power_per_ms, 0.0, 1e6) || !finite_in(light.ref_distance_mm, 0.0, 1e7) ||
        !finite_in(light.ambient_diffuse, 0.0, 1.0))
        return "light: led_power_per_ms, ref_distance_mm or ambient_diffuse out of range";
    for (double a : light.ambient_per_ms)
        if (!finite_in(a, 0.0, 1e6)) return "light: ambient_per_ms must be >= 0";
    if (auto e = sensor.validate(); !e.empty()) return e;

    // Normals are needed for shading; compute them from depth when absent.
    Scene with_normals;
    const Scene* sc = &scene_in;
    if (scene_in.normal[0].width() == 0) {
        with_normals = scene_in;
        with_normals.ensure_normals();
        sc = &with_normals;
    }
    const Scene& scene = *sc;
    const Camera& cam = scene.camera;
    width_ = cam.width;
    height_ = cam.height;
    ring_ = ring;
    light_ = light;
    sensor_ = sensor;
    const int n = ring.rig.size();
    const int w = width_, h = height_;

    Plane<float> frz;
    fr_inverse_depth(scene, ring.radius_mm, frz);
    shadow_.resize(static_cast<std::size_t>(n));
    diffuse_.resize(static_cast<std::size_t>(n));
    const bool gloss = scene.has_specular();
    specular_.resize(gloss ? static_cast<std::size_t>(n) : 0);
    std::vector<Vec3> led_pos(static_cast<std::size_t>(n));
    for (int i = 0; i < n; ++i) {
        const Vec2 u = direction_of(ring.rig.leds[static_cast<std::size_t>(i)].angle_deg);
        shadow_mask(frz, u, shadow_[static_cast<std::size_t>(i)]);
        diffuse_[static_cast<std::size_t>(i)].resize(w, h);
        if (gloss) specular_[static_cast<std::size_t>(i)].resize(w, h);
        led_pos[static_cast<std::size_t>(i)] = {ring.radius_mm * u.x, ring.radius_mm * u.y, 0.0};
    }
    for (int c = 0; c < 3; ++c) {
        albedo_[static_cast<std::size_t>(c)] = scene.albedo[static_cast<std::size_t>(c)];
        ambient_[static_cast<std::size_t>(c)].resize(w, h);
        linear_[static_cast<std::size_t>(c)].resize(w, h);
    }
    blur_tmp_.resize(w, h);

    const double m = ring.falloff_exponent;
    double ref = light.ref_distance_mm;
    if (ref <= 0.0) {
        // Auto: the median depth of the scene (every 4th pixel suffices).
        std::vector<float> z;
        for (int y = 0; y < h; y += 2)
            for (int x = 0; x < w; x += 2) z.push_back(scene.depth_mm.at(x, y));
        std::nth_element(z.begin(), z.begin() + static_cast<std::ptrdiff_t>(z.size() / 2), z.end());
        ref = z[z.size() / 2];
    }
    ref_distance_mm_ = ref;
    const double ref2 = ref * ref;
    const Vec3 up = normalize(scene.ambient_up);
    for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
            const double z = scene.depth_mm.at(x, y);
            const Vec3 p{z * (x - cam.cx) / cam.focal_px, z * (y - cam.cy) / cam.focal_px, z};
            const Vec3 nrm{scene.normal[0].at(x, y), scene.normal[1].at(x, y), scene.normal[2].at(x, y)};
            const Vec3 view = normalize(-p);
            const float ks = gloss ? scene.specular.at(x, y) : 0.0f;
            const double shin = gloss ? scene.shininess.at(x, y) : 1.0;
            for (int i = 0; i < n; ++i) {
                const std::size_t si = static_cast<std::size_t>(i);
                const Vec3 to_led = (light.far_field ? Vec3{} : led_pos[si]) - p;
                const double d2 = dot(to_led, to_led);
                const Vec3 l = to_led * (1.0 / std::sqrt(d2));
                const double cos_n = dot(nrm, l);
                double dval = 0.0, sval = 0.0;
                if (cos_n > 0.0 && shadow_[si].at(x, y) == 0) {
                    const double cos_e = std::max(0.0, -l.z); // LED faces +z
                    const double e = (m == 1.0 ? cos_e : std::pow(cos_e, m)) * ref2 / d2 * cos_n;
                    dval = e;
                    if (ks > 0.0f) {
                        const double nh = std::max(0.0, dot(nrm, normalize(l + view)));
                        sval = e * ks * (shin + 8.0) / 8.0 * std::pow(nh, shin);
                    }
                }
                diffuse_[si].at(x, y) = static_cast<float>(dval);
                if (gloss) specular_[si].at(x, y) = static_cast<float>(sval);
            }
            const double shade =
                light.ambient_diffuse + (1.0 - light.ambient_diffuse) * 0.5 * (1.0 + dot(nrm, up));
            for (std::size_t c = 0; c < 3; ++c)
                ambient_[c].at(x, y) = static_cast<float>(shade * scene.albedo[c].at(x, y));
        }
    }

    // Lens blur kernel (normalized Gaussian, radius 2.5 sigma).
    blur_kernel_.clear();
    if (sensor.blur_sigma_px > 0.05) {
        const int r = std::max(1, static_cast<int>(std::ceil(2.5 * sensor.blur_sigma_px)));
        double sum = 0.0;
        std::vector<double> k(static_cast<std::size_t>(2 * r + 1));
        for (int i = -r; i <= r; ++i)
            sum += k[static_cast<std::size_t>(i + r)] =
                std::exp(-0.5 * i * i / (sensor.blur_sigma_px * sensor.blur_sigma_px));
        for (double v : k) blur_kernel_.push_back(static_cast<float>(v / sum));
    }
    // Output transfer, tabulated: ADC code (or, without an ADC, a fine step
    // of the linear signal) -> tone curve -> 8-bit code.
    const std::size_t lut_size = sensor.adc_bits > 0 ? (std::size_t{1} << sensor.adc_bits) : 16384;
    lut_.resize(lut_size);
    for (std::size_t i = 0; i < lut_.size(); ++i) {
        const double v = static_cast<double>(i) / static_cast<double>(lut_.size() - 1);
        lut_[i] = static_cast<std::uint8_t>(std::clamp(std::floor(sensor.encode(v) + 0.5), 0.0, 255.0));
    }
    mix_.assign(static_cast<std::size_t>(n) * 3, 0.0f);
    leds_ = n;

    // Auto exposure on the noise-free white frame (1 ms probe; everything is
    // linear in exposure when the flash spans it).
    exposure_ms_ = sensor.exposure_ms;
    gain_ = sensor.analog_gain;
    if (sensor.auto_exposure) {
        const std::vector<float> duty = duty_white(ring.rig);
        FrameRequest probe;
        probe.duty = duty;
        probe.exposure_ms = 1.0;
        accumulate(probe);
        std::vector<float> v;
        v.reserve(static_cast<std::size_t>(w) * h / 4 + 16);
        for (int y = 0; y < h; y += 2)
            for (int x = 0; x < w; x += 2)
                v.push_back(std::max({linear_[0].at(x, y), linear_[1].at(x, y), linear_[2].at(x, y)}));
        const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(sensor.ae_percentile * static_cast<double>(v.size() - 1)));
        std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
        if (v[k] > 1e-9f) exposure_ms_ = std::clamp(sensor.ae_target / v[k], 1e-3, 1e4);
        // Past the longest exposure, the gain rises instead (AGC), up to its limit.
        if (sensor.ae_max_exposure_ms > 0.0 && exposure_ms_ > sensor.ae_max_exposure_ms) {
            const double g = std::clamp(gain_ * exposure_ms_ / sensor.ae_max_exposure_ms, gain_, std::max(gain_, sensor.ae_max_gain));
            exposure_ms_ = exposure_ms_ * gain_ / g;
            gain_ = g;
        }
    }
    return {};
}

std::string VirtualRig::check(const FrameRequest& r) const {
    if (leds_ == 0) return "virtual rig: render before a successful setup";
    if (r.duty.size() != static_cast<std::size_t>(leds_) * 3)
        return "virtual rig: " + std::to_string(r.duty.size()) + " duty values for " + std::to_string(leds_) +
               " LEDs (need " + std::to_string(leds_ * 3) + ")";
    for (float d : r.duty)
        if (!std::isfinite(d)) return "virtual rig: duty values must be finite";
    if (!std::isfinite(r.exposure_ms) || !std::isfinite(r.flash_ms) || r.exposure_ms > 1e6 || r.flash_ms > 1e6)
        return "virtual rig: exposure_ms and flash_ms must be finite";
    if (!std::isfinite(r.analog_gain) || r.analog_gain > 1e3) return "virtual rig: analog_gain must be finite and at most 1000";
    return {};
}

void VirtualRig::accumulate(const FrameRequest& r) {
    const int w = width_, h = height_, n = leds_;
    const double exposure = exposure_of(r);
    // Light outside the exposure window is not integrated.
    const double window = r.flash_ms > 0.0 ? std::min(r.flash_ms, exposure) : exposure;
    const double g = gain_of(r);
    bool any_led = false;
    for (int i = 0; i < n; ++i) {
        const float* d = r.duty.data() + 3 * i;
        const std::array<float, 3> rgb = ring_.response_of(i).emit(d);
        for (std::size_t c = 0; c < 3; ++c) {
            const float k = static_cast<float>(light_.led_power_per_ms * window * g * rgb[c]);
            mix_[static_cast<std::size_t>(3 * i) + c] = k;
            any_led = any_led || k != 0.0f;
        }
    }
    float amb[3];
    for (std::size_t c = 0; c < 3; ++c) amb[c] = static_cast<float>(light_.ambient_per_ms[c] * exposure * g);

    const std::size_t ws = static_cast<std::size_t>(w);
    for (int y = 0; y < h; ++y) {
        const std::size_t off = static_cast<std::size_t>(y) * ws;
        float* lr = linear_[0].data() + off;
        float* lg = linear_[1].data() + off;
        float* lb = linear_[2].data() + off;
        std::fill(lr, lr + w, 0.0f);
        std::fill(lg, lg + w, 0.0f);
        std::fill(lb, lb + w, 0.0f);
        // A frame is a weighted sum of the N per-LED maps: SIMD-friendly rows.
        for (int i = 0; any_led && i < n; ++i) {
            const float kr = mix_[static_cast<std::size_t>(3 * i)], kg = mix_[static_cast<std::size_t>(3 * i + 1)],
                        kb = mix_[static_cast<std::size_t>(3 * i + 2)];
            if (kr == 0.0f && kg == 0.0f && kb == 0.0f) continue;
            const float* d = diffuse_[static_cast<std::size_t>(i)].data() + off;
            for (int x = 0; x < w; ++x) {
                lr[x] += kr * d[x];
                lg[x] += kg * d[x];
                lb[x] += kb * d[x];
            }
        }
        const float* ar = albedo_[0].data() + off;
        const float* ag = albedo_[1].data() + off;
        const float* ab = albedo_[2].data() + off;
        const float* mr = ambient_[0].data() + off;
        const float* mg = ambient_[1].data() + off;
        const float* mb = ambient_[2].data() + off;
        for (int x = 0; x < w; ++x) {
            lr[x] = lr[x] * ar[x] + amb[0] * mr[x];
            lg[x] = lg[x] * ag[x] + amb[1] * mg[x];
            lb[x] = lb[x] * ab[x] + amb[2] * mb[x];
        }
        // Highlights take the light's color, not the albedo's (dielectric gloss).
        for (std::size_t i = 0; any_led && i < specular_.size(); ++i) {
            const float kr = mix_[3 * i], kg = mix_[3 * i + 1], kb = mix_[3 * i + 2];
            if (kr == 0.0f && kg == 0.0f && kb == 0.0f) continue;
            const float* s = specular_[i].data() + off;
            for (int x = 0; x < w; ++x) {
                lr[x] += kr * s[x];
                lg[x] += kg * s[x];
                lb[x] += kb * s[x];
            }
        }
    }
}

void VirtualRig::blur() {
    if (blur_kernel_.empty()) return;
    const int w = width_, h = height_;
    const int r = static_cast<int>(blur_kernel_.size() / 2);
    const float* k = blur_kernel_.data() + r;
    for (auto& plane : linear_) {
        float* src = plane.data();
        float* tmp = blur_tmp_.data();
        // Horizontal pass into tmp, border replicated.
        for (int y = 0; y < h; ++y) {
            const float* s = src + static_cast<std::size_t>(y) * w;
            float* t = tmp + static_cast<std::size_t>(y) * w;
            for (int x = 0; x < w; ++x) {
                float acc = 0.0f;
                if (x >= r && x < w - r) {
                    for (int i = -r; i <= r; ++i) acc += k[i] * s[x + i];
                } else {
                    for (int i = -r; i <= r; ++i) acc += k[i] * s[std::clamp(x + i, 0, w - 1)];
                }
                t[x] = acc;
            }
        }
        // Vertical pass back, row by row so the inner loop runs along x.
        for (int y = 0; y < h; ++y) {
            float* d = src + static_cast<std::size_t>(y) * w;
            std::fill(d, d + w, 0.0f);
            for (int i = -r; i <= r; ++i) {
                const float* t = tmp + static_cast<std::size_t>(std::clamp(y + i, 0, h - 1)) * w;
                const float ki = k[i];
                for (int x = 0; x < w; ++x) d[x] += ki * t[x];
            }
        }
    }
}

std::string VirtualRig::render_linear(const FrameRequest& request, std::array<Plane<float>, 3>& out) {
    if (auto e = check(request); !e.empty()) return e;
    accumulate(request);
    blur();
    for (std::size_t c = 0; c < 3; ++c) {
        if (out[c].width() != width_ || out[c].height() != height_) out[c].resize(width_, height_);
        std::copy_n(linear_[c].data(), static_cast<std::size_t>(width_) * height_, out[c].data());
    }
    return {};
}

std::string VirtualRig::render(const FrameRequest& request, ColorImage& out) {
    if (auto e = check(request); !e.empty()) return e;
    accumulate(request);
    blur();
    if (out.width != width_ || out.height != height_ ||
        out.pixels.size() != static_cast<std::size_t>(width_) * height_ * 3)
        out = ColorImage(width_, height_);

    const float gain = static_cast<float>(gain_of(request));
    const float fw = static_cast<float>(sensor_.full_well_e);
    const float rn2 = static_cast<float>(sensor_.read_noise_e * sensor_.read_noise_e);
    const float to_e = fw / gain, to_v = gain / fw;
    const bool noise = sensor_.noise;
    const double exposure = exposure_of(request);
    const float dark = static_cast<float>(sensor_.dark_current_e_per_s * exposure * 1e-3);
    const float prnu = static_cast<float>(sensor_.prnu);
    const float lut_max = static_cast<float>(lut_.size() - 1);
    const std::uint64_t key = mix64(request.noise_seed ^ 0x6E6F697365ull);
    const std::size_t npix = static_cast<std::size_t>(width_) * height_;
    std::uint8_t* o = out.pixels.data();
    // Electrons at the photosite: the signal with the pixel's own response
    // (PRNU), clipped at full well, plus dark current; then shot noise
    // (Poisson ~ Gaussian, var = e) and read noise; the mean dark signal is
    // removed with the black level. `k` keys the pixel and channel.
    auto photosite = [&](float v, std::size_t k) {
        if (!noise) return v;
        float e = v * to_e;
        if (prnu > 0.0f) e *= 1.0f + prnu * fixed_gauss(k);
        e = std::clamp(e, 0.0f, fw) + dark;
        const float sigma = std::sqrt(e + rn2);
        return (e - dark + sigma * gauss(key, k)) * to_v;
    };
    // The colour filters and the ISP's colour processing (SensorModel::
    // colour_response, white_balance, ccm): the raw channel k at pixel p is
    // (colour_response x)_k / gain_k of the scene's linear colour x; its ADC
    // codes are mixed by ccm[c][k] gain_k (a tuned camera's ccm gives x
    // back, the raw channels' noise mixed), clipped and tone-mapped.
    const bool colour = !sensor_.plain_colour();
    float to_raw[3][3] = {}, to_out[3][3] = {};
    if (colour) {
        const auto& resp = sensor_.colour_response;
        for (std::size_t k = 0; k < 3; ++k)
            for (std::size_t j = 0; j < 3; ++j) {
                to_raw[k][j] = static_cast<float>(resp[k][j] / sensor_.white_balance[k]);
                to_out[k][j] = static_cast<float>(sensor_.ccm[k][j] * sensor_.white_balance[j]);
            }
    }
    auto raw_signal = [&](std::size_t p, std::size_t k) {
        if (!colour) return linear_[k].data()[p];
        return to_raw[k][0] * linear_[0].data()[p] + to_raw[k][1] * linear_[1].data()[p] + to_raw[k][2] * linear_[2].data()[p];
    };
    auto tone = [&](const float q[3], std::uint8_t* dst) {
        for (std::size_t c = 0; c < 3; ++c) {
            const float v = colour ? std::clamp(to_out[c][0] * q[0] + to_out[c][1] * q[1] + to_out[c][2] * q[2], 0.0f, lut_max) : q[c];
            dst[c] = lut_[static_cast<std::size_t>(v + 0.5f)];
        }
    };
    if (sensor_.demosaic) {
        // One channel per photosite (RGGB), its noise and ADC code; then each pixel's missing channels
        // from the nearest sites of theirs (bilinear_taps()), and the tone curve.
        const int w = width_, h = height_;
        if (raw_.size() != npix) raw_.assign(npix, 0.0f);
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                const std::size_t p = static_cast<std::size_t>(y) * w + x;
                const int c = mosaic_site(x, y);
                const float v = photosite(raw_signal(p, static_cast<std::size_t>(c)), p * 3 + static_cast<std::size_t>(c));
                raw_[p] = std::floor(std::clamp(v, 0.0f, 1.0f) * lut_max + 0.5f); // the ADC's code
            }
        auto at = [&](int x, int y) {
            // Mirrored at the borders, which keeps the mosaic's phase.
            x = x < 0 ? -x : (x >= w ? 2 * w - 2 - x : x);
            y = y < 0 ? -y : (y >= h ? 2 * h - 2 - y : y);
            return raw_[static_cast<std::size_t>(std::clamp(y, 0, h - 1)) * w + std::clamp(x, 0, w - 1)];
        };
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) {
                float rgb[3];
                for (int c = 0; c < 3; ++c) {
                    int dx[4], dy[4];
                    double wt[4];
                    const int n = bilinear_taps(x, y, c, dx, dy, wt);
                    float v = 0.0f; // sums of integer codes times 1, 1/2 or 1/4: exact in any order
                    for (int t = 0; t < n; ++t) v += static_cast<float>(wt[t]) * at(x + dx[t], y + dy[t]);
                    rgb[c] = v;
                }
                const std::size_t p = static_cast<std::size_t>(y) * w + x;
                tone(rgb, o + p * 3);
            }
        return {};
    }
    if (colour) {
        for (std::size_t p = 0; p < npix; ++p) {
            float q[3];
            for (std::size_t k = 0; k < 3; ++k) q[k] = std::floor(std::clamp(photosite(raw_signal(p, k), p * 3 + k), 0.0f, 1.0f) * lut_max + 0.5f);
            tone(q, o + p * 3);
        }
        return {};
    }
    for (std::size_t c = 0; c < 3; ++c) {
        const float* l = linear_[c].data();
        for (std::size_t p = 0; p < npix; ++p) {
            const float v = photosite(l[p], p * 3 + c);
            // ADC (clipped at 0 and full scale), then the ISP's tone curve.
            const float f = std::clamp(v, 0.0f, 1.0f) * lut_max + 0.5f;
            o[p * 3 + c] = lut_[static_cast<std::size_t>(f)];
        }
    }
    return {};
}

} // namespace rfcam::sim
