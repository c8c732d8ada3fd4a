// SPDX-License-Identifier: MIT
// The virtual rig's renderer: LED ring, light, sensor; one frame per LED state.
//
// Physics (see docs/virtual-rig.md):
// - LED i sits in the lens plane at radius_mm in image direction angle_deg.
//   A pixel is in its shadow when the depth map is nearer than the ray to the
//   LED somewhere along it: that ray projects onto p + s*u_i with inverse
//   depth 1/z(s) = 1/Z(p) + s/(f*r).
// - Lambertian shading with each LED's own direction and 1/d^2, the LED's
//   radiant intensity falling off as cos^m off its axis (the optical axis),
//   optional normalized Blinn-Phong highlights, and ambient light with its
//   own color and a soft top-down gradient.
// - Each LED has three sub-LEDs driven by duty cycles in [0, 1]. Light
//   integrates as on-time: duty * flash_ms. The response of LED i maps duty
//   to camera RGB: rgb = crosstalk * (gain .* max(0, duty - offset)).
// - Sensor: exposure, analog gain, shot and read noise (seeded, counter-based,
//   so a frame is reproducible bit for bit), dark current, PRNU, ADC,
//   saturation, an ISP tone curve (sRGB by default) to 8 bits; a small
//   Gaussian lens blur before the sensor.
//
// Speed: setup() precomputes, per LED, shadow x shading maps once; render()
// is then a weighted sum of those maps plus ambient, blur and noise, and
// allocates nothing once the output image has the right size.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/colour_matrix.hpp"
#include "rfcam/pipeline/noise.hpp"
#include "rfcam/pipeline/rig.hpp"
#include "rfcam/rig/scene.hpp"

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::sim {

/// How one RGB LED turns its three duty cycles into light as the camera sees
/// it (camera RGB, relative to an ideal sub-LED at duty 1). Plain data, so a
/// calibration test can compare what it measured with the truth.
struct LedResponse {
    std::array<float, 3> gain{1.0f, 1.0f, 1.0f};   // per sub-LED (R, G, B)
    std::array<float, 3> offset{0.0f, 0.0f, 0.0f}; // dead zone (turn-on delay) in duty units
    /// crosstalk[c][k]: camera channel c's response to sub-LED k.
    std::array<std::array<float, 3>, 3> crosstalk{{{1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}, {0.0f, 0.0f, 1.0f}}};

    /// Camera RGB of duty cycles (clamped to [0, 1]).
    [[nodiscard]] std::array<float, 3> emit(const float duty[3]) const;
    [[nodiscard]] bool is_ideal() const;
};

struct RingModel {
    Rig rig;                     // LED angles and hues, in ring order
    double radius_mm = 30.0;     // LEDs in the lens plane at this distance from the optical axis
    std::vector<LedResponse> response; // per LED; empty = ideal
    double falloff_exponent = 1.0;     // radiant intensity ~ cos^m of the off-axis angle

    /// The paper's ring: N LEDs at 360/N * i, hue 360/N * i.
    static RingModel regular(int n, double radius_mm = 30.0);
    /// Feris et al.'s RGB rig: LEDs at 0, 135, 225 degrees with hues 0, 120, 240.
    static RingModel feris_rgb(double radius_mm = 30.0);
    /// Replaces the responses with non-ideal ones drawn from `seed`: gains
    /// 1 +- spread, cross-talk up to spread/2, dead zones up to spread/4.
    void randomize_response(double spread, std::uint64_t seed);
    [[nodiscard]] const LedResponse& response_of(int led) const;
    [[nodiscard]] std::string validate() const;
};

struct LightModel {
    /// Camera signal (fraction of full scale at analog gain 1) that one
    /// sub-LED at duty 1 adds per ms of on-time to a white Lambertian surface
    /// at ref_distance_mm on the axis, facing the camera.
    double led_power_per_ms = 0.02;
    /// 0: the scene's median depth (a flash sized for the scene's distance,
    /// so ambient light is ~10% of the ring's light in every scene; file
    /// scenes such as Middlebury lie 1-6 m away).
    double ref_distance_mm = 0.0;
    /// Ambient light: the same units per ms of exposure on a white surface
    /// facing ambient_up (a warm room light at ~10% of the 8-LED ring).
    std::array<double, 3> ambient_per_ms{0.0088, 0.0080, 0.0066};
    /// Share of the ambient light that comes from all around (the rest from ambient_up).
    double ambient_diffuse = 0.6;
    /// The paper's idealization: shade every LED as if it sat at the lens
    /// center (same direction and distance), so only shadows tell LEDs apart.
    /// Off by default: a real ring is near the scene, and an off-axis point is
    /// nearer to some LEDs (irradiance ~ Z^2/d^4 on a fronto-parallel plane:
    /// ~12% between opposite LEDs 65 mm off axis at 400 mm), which tints
    /// non-shadow regions slightly toward those LEDs' hues.
    bool far_field = false;
};

/// How the camera's ISP encodes the linear signal into 8-bit output codes:
/// Linear (code = black + (255 - black) x), Gamma (x^(1/gamma)) or Srgb (the
/// sRGB transfer function, IEC 61966-2-1, as a libcamera RGB stream is
/// encoded); the pipeline's OutputTone, which ColourUnmixer decodes.
using ToneCurve = OutputTone;
/// "linear", "gamma", "srgb".
inline const char* tone_curve_name(ToneCurve t) { return output_tone_name(t); }
inline bool parse_tone_curve(std::string_view name, ToneCurve& out) { return parse_output_tone(name, out); }

/// The sensor and its ISP, by default as a libcamera RGB stream from a
/// global-shutter sensor of the IMX296 class delivers it (figures and their
/// sources: docs/virtual-rig.md, "Sensor").
struct SensorModel {
    /// When set, setup() picks exposure_ms so that the ae_percentile of the
    /// all-white frame's brightest channel lands at ae_target of full scale
    /// (linear), up to ae_max_exposure_ms; beyond it, the analog gain rises
    /// (from analog_gain up to ae_max_gain), as a camera's AGC does in dim scenes.
    bool auto_exposure = true;
    double ae_target = 0.75;
    double ae_percentile = 0.99;
    double ae_max_exposure_ms = 30.0; // the flash window of a 30 fps frame
    double ae_max_gain = 16.0;
    double exposure_ms = 10.0;
    double analog_gain = 1.0;      // fixed gain, or the lowest AE uses
    double full_well_e = 10000.0;  // electrons at full scale and gain 1 (saturation capacity)
    double read_noise_e = 2.5;     // temporal dark noise, electrons rms
    double dark_current_e_per_s = 20.0; // mean dark signal; its shot noise stays after black-level subtraction
    double prnu = 0.01;            // pixel response non-uniformity, rms (fixed pattern, the same in every frame)
    int adc_bits = 10;             // 0: no ADC quantization before the tone curve
    double black_level_dn = 0.0;   // pedestal left in the output codes (the ISP subtracts the sensor's)
    ToneCurve tone = ToneCurve::Srgb;
    double gamma = 2.2;            // ToneCurve::Gamma's exponent
    bool noise = true;
    double blur_sigma_px = 0.5;    // lens and demosaic blur; 0 disables it
    /// A colour filter array and the ISP's demosaic: each photosite samples
    /// one channel of an RGGB mosaic (R at even x and y, B at odd x and y)
    /// with its own noise, and the missing two channels are bilinear
    /// averages of the nearest 2 or 4 sites of that channel, as a simple
    /// ISP interpolates. The output's noise is then correlated between
    /// neighbours: lower per pixel (on average 0.625 (G) and 0.5625 (R, B)
    /// of a site's variance), higher once pooled (noise_sigma() with a
    /// channel). Off by default.
    bool demosaic = false;
    /// The colour filters and the ISP's colour processing. The sensor's
    /// white-balanced raw channels are colour_response times the scene's
    /// linear colour (the filters' overlap: a real sensor sees a red light
    /// in G and B as well); raw channel k is that over white_balance[k] (the
    /// sensor's relative sensitivity to the scene's white); the ISP's colour
    /// correction matrix `ccm` (large negative off-diagonal terms) mixes the
    /// white-balanced raw channels into the output's linear RGB before the
    /// tone curve. A tuned camera's ccm is colour_response^-1, so its output
    /// is the scene's colour; with the identity ccm (what rfcamd asks the
    /// camera for) the output is the white-balanced raw, less saturated.
    /// The noise differs either way: a channel the gains raise has that many
    /// times fewer electrons, and the matrix mixes and amplifies the raw
    /// channels' noise, so the output channels' noise is larger and
    /// correlated between channels. All identity and 1 by default;
    /// with_imx296_isp() gives the Raspberry Pi tuning's.
    std::array<double, 3> white_balance{1.0, 1.0, 1.0};
    std::array<std::array<double, 3>, 3> ccm{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
    std::array<std::array<double, 3>, 3> colour_response{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
    /// Whether white_balance, ccm and colour_response are the identity (the raw channels are the output's).
    [[nodiscard]] bool plain_colour() const;
    /// This model with the sensor and colour processing of the Raspberry Pi
    /// IMX296 tuning (libcamera's imx296.json at 5600 K): white-balance gains
    /// R 3.39, G 1, B 1.63 (its daylight grey's raw R/G 0.295 and B/G 0.612),
    /// colour_response the inverse of its colour matrix [2.046 -0.748 -0.298;
    /// -0.363 1.990 -0.627; -0.093 -0.465 1.559] (the sensor that matrix was
    /// tuned for) and, with `matrix`, that matrix as ccm; without, the
    /// identity rfcamd asks the camera for (docs/daemon.md, "The camera's
    /// colour processing"), so the output is the white-balanced raw.
    [[nodiscard]] SensorModel with_imx296_isp(bool matrix = true) const;
    /// The colour matrix and tone curve, as the camera reports them
    /// (ColourUnmixer's input; the black level is not part of it).
    [[nodiscard]] CameraColour camera_colour() const;
    /// This model with the identity ccm: the camera as its frames are once
    /// ColourUnmixer has taken its matrix out (filters and gains kept).
    [[nodiscard]] SensorModel without_matrix() const;

    /// The tone curve: linear signal x in [0, 1] -> output code (unrounded).
    [[nodiscard]] double encode(double x) const;
    /// Its derivative d code / d x.
    [[nodiscard]] double encode_slope(double x) const;
    /// The linear signal whose code is `code` (inverse of encode()).
    [[nodiscard]] double decode(double code) const;
    /// Temporal noise (sigma of the output code between frames) at a mean
    /// output code, for analog gain `gain` and exposure `exposure_ms`:
    /// shot noise of signal and dark current, read noise, ADC and 8-bit
    /// quantization, propagated through the tone curve. The same for every
    /// channel (the channels share the pixel design): a photosite's, before
    /// the demosaic and the colour processing (white_balance, ccm).
    [[nodiscard]] double noise_sigma(double code, double gain, double exposure) const;
    /// The same for one channel (0 R, 1 G, 2 B) as a noise curve means it
    /// (NoiseCurve: the spread of the code pooled over 3x3 with weights
    /// (1 2 1) x (1 2 1) / 16, over that pooling's gain for independent
    /// pixels): with `demosaic`, 1.42 (G) and 2.13 (R, B) times a site's
    /// variance, since the interpolated pixels share their sites' noise;
    /// without it, noise_sigma(); with the colour processing (white_balance,
    /// ccm), that of a grey surface's output channel (its raw channels
    /// mixed by ccm times the gains).
    [[nodiscard]] double noise_sigma(double code, double gain, double exposure, int channel) const;
    /// With `demosaic`, the variance of a channel (0 R, 1 G, 2 B) at the
    /// extractor's pooling scale in units of a photosite's: the bilinear
    /// demosaic's and the pooling's (kPoolTaps) weights combined, averaged
    /// over the mosaic's four phases (205/144 for G, 1225/576 for R and B).
    [[nodiscard]] static double demosaic_pooled_factor(int channel);
    /// The bilinear RGGB demosaic's PoolingRatios (the sharp pooling's and the
    /// lines' variance over what the curve implies for independent pixels):
    /// what noise_curve() carries when `demosaic` is on.
    [[nodiscard]] static PoolingRatios demosaic_pooling_ratios();
    /// noise_sigma() sampled at `levels`, as a NoiseCurve.
    [[nodiscard]] NoiseCurve noise_curve(const std::vector<float>& levels, double gain, double exposure) const;
    [[nodiscard]] std::string validate() const;
};

/// The ring's chroma as `sensor` delivers it (TwoShotParams::ring_chroma):
/// each LED's M1 colour minus its M2 colour (the contrast a shadow of that
/// LED leaves), through the LED's response, the colour filters and the
/// colour matrix, over the ring's white, against the same for ideal LEDs
/// and a plain sensor; the mean over the LEDs' hexagon chroma lengths. 1
/// for the default ring and sensor.
double ring_chroma(const RingModel& ring, const SensorModel& sensor);

/// `rfcam sim render --isp` and `rfcam eval --isp`: "imx296" (the tuning's
/// gains and colour matrix: SensorModel::with_imx296_isp()) or
/// "imx296-identity" (its gains with the identity matrix, as rfcamd asks the
/// camera for) on `s`; "none" leaves it. An error names the modes.
std::string apply_isp_colour(std::string_view mode, SensorModel& s);

/// The code levels a noise curve is sampled at by default (2 .. 250).
std::vector<float> default_noise_levels();

/// One frame: the duty cycles the MCU lit and the sensor's exposure.
struct FrameRequest {
    /// N*3 values in LED order, (R, G, B) per LED, each in [0, 1].
    std::span<const float> duty;
    double exposure_ms = 0.0; // <= 0: the rig's (auto) exposure
    double flash_ms = 0.0;    // PWM window inside the exposure; <= 0: the whole exposure
    double analog_gain = 0.0; // <= 0: the rig's (auto) gain
    std::uint64_t noise_seed = 0; // noise is a pure function of (seed, pixel, channel)
};

class VirtualRig {
public:
    /// Precomputes shadow masks and per-LED irradiance maps for the scene.
    /// Returns an empty string on success, otherwise what is wrong.
    std::string setup(const Scene& scene, const RingModel& ring, const LightModel& light,
                      const SensorModel& sensor);

    /// Renders one 8-bit RGB frame (out is resized only when its size differs).
    std::string render(const FrameRequest& request, ColorImage& out);

    /// The noise-free linear signal (fraction of full scale after analog
    /// gain, before clipping), after the lens blur: what render() quantizes.
    std::string render_linear(const FrameRequest& request, std::array<Plane<float>, 3>& out);

    [[nodiscard]] bool ready() const { return leds_ > 0; }
    [[nodiscard]] int width() const { return width_; }
    [[nodiscard]] int height() const { return height_; }
    [[nodiscard]] int leds() const { return leds_; }
    /// The exposure render() uses when the request gives none (auto or fixed).
    [[nodiscard]] double exposure_ms() const { return exposure_ms_; }
    /// The analog gain every frame is taken at (auto exposure may raise it).
    [[nodiscard]] double analog_gain() const { return gain_; }
    /// The sensor's temporal noise at this setup's gain and exposure: the
    /// truth a calibration measures, and what the extractor is given.
    [[nodiscard]] NoiseCurve noise_curve() const;
    /// The distance at which led_power_per_ms applies (auto: median depth).
    [[nodiscard]] double ref_distance_mm() const { return ref_distance_mm_; }
    [[nodiscard]] const RingModel& ring() const { return ring_; }
    [[nodiscard]] const SensorModel& sensor() const { return sensor_; }
    /// Per LED, 1 where the pixel is in that LED's shadow.
    [[nodiscard]] const std::vector<Plane<std::uint8_t>>& shadow_masks() const { return shadow_; }

private:
    std::string check(const FrameRequest& r) const;
    /// The request's exposure and gain, or the rig's where it gives none (<= 0).
    [[nodiscard]] double exposure_of(const FrameRequest& r) const { return r.exposure_ms > 0.0 ? r.exposure_ms : exposure_ms_; }
    [[nodiscard]] double gain_of(const FrameRequest& r) const { return r.analog_gain > 0.0 ? r.analog_gain : gain_; }
    void accumulate(const FrameRequest& r);
    void blur();

    int width_ = 0, height_ = 0, leds_ = 0;
    RingModel ring_;
    LightModel light_;
    SensorModel sensor_;
    double exposure_ms_ = 0.0;
    double gain_ = 1.0;
    double ref_distance_mm_ = 0.0;
    std::vector<Plane<std::uint8_t>> shadow_;
    std::vector<Plane<float>> diffuse_;  // per LED: shadow * cos * falloff / d^2 (albedo applied per frame)
    std::vector<Plane<float>> specular_; // per LED: shadow * Blinn-Phong (empty without gloss)
    std::array<Plane<float>, 3> albedo_;
    std::array<Plane<float>, 3> ambient_; // albedo * ambient shading
    std::array<Plane<float>, 3> linear_;  // per-frame scratch
    Plane<float> blur_tmp_;
    std::vector<float> raw_; // SensorModel::demosaic: the mosaic's ADC codes
    std::vector<float> blur_kernel_;
    std::vector<float> mix_;       // per-frame N x 3 weights
    std::vector<std::uint8_t> lut_; // ADC code (or a fine linear step without ADC) -> output code
};

} // namespace rfcam::sim
