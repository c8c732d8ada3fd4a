// SPDX-License-Identifier: MIT
// HSV exactly as OpenCV defines it for float images, and the hue-saturation plane.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/params.hpp"

#include <numbers>

namespace rfcam {

struct Hsv {
    float h = 0.0f; // degrees, [0, 360)
    float s = 0.0f; // [0, 1]
    float v = 0.0f; // [0, 1]
};

/// OpenCV's RGB -> HSV for float input in [0, 1] (cv::cvtColor with
/// COLOR_RGB2HSV on CV_32FC3), reproduced operation for operation:
///   v = max(r, g, b), d = v - min(r, g, b), s = d / (|v| + FLT_EPSILON),
///   h = 60 * (g - b) / (d + FLT_EPSILON)          if v == r
///       60 * (b - r) / (d + FLT_EPSILON) + 120    else if v == g
///       60 * (r - g) / (d + FLT_EPSILON) + 240    otherwise; h += 360 if h < 0.
Hsv rgb_to_hsv(float r, float g, float b);

/// The pixel's position on the hue-saturation plane: s * (cos h, sin h).
struct HsPoint {
    float x = 0.0f;
    float y = 0.0f;
};
HsPoint hs_point(const Hsv& c);

/// HsPlane::Hexagon: a pixel's hexagon chroma (a, b) and value, from 8-bit
/// channel values, computed in exactly this order so every implementation
/// gets the same bits:
///   a = r - (g + b) * 0.5,  b = 0.8660254 * (g - b),  v = max(max(r, g, b), floor).
/// Its hue-saturation point is (a, b) / v (floor >= 1 keeps black at the
/// origin; see kDefaultDarkFloor).
struct Chroma {
    float a = 0.0f, b = 0.0f, v = 1.0f;
};
Chroma hexagon_chroma(float r, float g, float b, float floor);

/// Equation 1 on the hexagon plane: |(a1, b1) / v1 - (a2, b2) / v2|, as
/// sqrt(ex * ex + ey * ey) * (1 / (v1 * v2)) with e = c1 * v2 - c2 * v1
/// (one division per pixel pair).
float hexagon_distance(const Chroma& c1, const Chroma& c2);

/// The hexagon saturation |(a, b)| / v (single-shot confidence).
float hexagon_saturation(const Chroma& c);

/// The hexagon hue test: the angle of (a, b) strictly within the tolerance
/// of the unit hue vector (hue_x, hue_y), c = cos(tolerance). Scale
/// invariant, so it takes the raw chroma; evaluated without a root as
///   c >= 0: dot > 0 && dot*dot > (c*c) * n2;   c < 0: dot > 0 || dot*dot < (c*c) * n2,
/// with dot = a * hue_x + b * hue_y and n2 = a * a + b * b; c == 0 (a 90
/// degree tolerance) is exactly dot > 0.
bool hexagon_hue_within(float a, float b, float hue_x, float hue_y, float cos_tol);

/// Method::TwoShot's per-pixel constants, from TwoShotParams (see
/// NoiseAware::from): per channel var(M1) + var(M2) = k0 + k1 s + k2 t with
/// s = M1 + M2, t = s^2 + d^2, d = M1 - M2 (the quadratic NoiseModel at M1
/// and M2), floored at vfloor; shrink2 and sig2 are the squared shrink and
/// significance.
struct NoiseAware {
    float k0[3] = {}, k1[3] = {}, k2[3] = {};
    float vfloor = 1.0f / 6.0f;
    float shrink2 = 4.0f, sig2 = 9.0f;
    bool lines = true; // TwoShotParams::line_pooling
    /// The sharp pooling's and the lines' variances times these per channel
    /// (PoolingRatios of the noise model: sharp; lines along rows and columns,
    /// [0]; along diagonals, [1]); `correlated` where any is not 1.
    float sharp_ratio[3] = {1.0f, 1.0f, 1.0f};
    float line_ratio[2][3] = {{1.0f, 1.0f, 1.0f}, {1.0f, 1.0f, 1.0f}};
    bool correlated = false;
    static NoiseAware from(const TwoShotParams& p);
    /// The lines' threshold (light_sharper()): sig2 + ln 4, from sig2 so the two never disagree.
    [[nodiscard]] float line_sig2() const { return sig2 + static_cast<float>(std::numbers::ln2) * 2.0f; }
};

/// Method::TwoShot, first step, at one pixel: M1 and M2 as 8-bit code
/// values (R, G, B). Computed in exactly this order by every implementation:
///   per channel: s = m1 + m2, d = m1 - m2, var = max(k0 + s k1 + (s s + d d) k2, vfloor),
///                den = s s + shrink2 var;
///   inv = 1 / (den_r (den_g den_b));
///   q_r = s_r (den_g den_b) inv, q_g = s_g (den_r den_b) inv, q_b = s_b (den_r den_g) inv,
///   q = 0 where m1 or m2 is 255 (clipped: the channel says nothing);
///   r = d q (the light's contrast, pulled to neutral where s is weak), rv = (var q) q (its variance);
///   a = r_r - (r_g + r_b) 0.5, b = 0.8660254 (r_g - r_b) (the light's chroma);
///   rv_r, rv_g, rv_b are the channels' variances, from which the chroma's
///   covariance follows (light_sharper()).
struct LightChroma {
    float a = 0.0f, b = 0.0f;
    float rv[3] = {};
};
LightChroma light_chroma(const float m1[3], const float m2[3], const NoiseAware& k);

/// Method::TwoShot, second step: the light's chroma averaged over the 3x3
/// neighbourhood twice and tested against its own noise. The chroma c is a
/// linear map H of the three channels' contrasts, so its covariance is
/// H diag(var_r, var_g, var_b) H^T, and its margin over the noise is
///   e = |c|^2 (1 - 2 sig2 / m^2),  m^2 = c^T cov^-1 c (the squared Mahalanobis length):
/// where the noise is the same in every direction of the chroma plane this is
/// |c|^2 - sig2 trace(cov); on a saturated surface, whose dark channels are
/// noisy and bright one precise, a chroma along the noisy direction needs
/// more, one along the precise direction less. With S the channels'
/// variances up to a scale t (cov = S / t'), m^2 = q / (det t') with
///   q = (S_r (B B) + S_g (u1 u1)) + S_b (u2 u2)  (c^T adj(S) c; u1 = 0.8660254 A + 0.5 B,
///       u2 = 0.8660254 A - 0.5 B: c's components across each channel's axis),
///   det = 0.75 x, x = S_r (S_g + S_b) + S_g S_b   (det(S): a sum of products, never a cancellation),
/// so e = n / q with n = c2 (q - (0.75 t) x), c2 = A A + B B, t = 2 sig2 t'.
/// Where x is 0 (at most one channel unclipped) the light's hue cannot be
/// judged: no margin. q is 0 only where c is (then n is 0 as well).
///
/// The broad pooling has weights (1 2 1) x (1 2 1) / 16 (the variances then
/// (1 4 1) x (1 4 1) / 256 of the pixels'), from the sums
///   sa, sb = sum w a, sum w b  (w = (1 2 1) x (1 2 1)),  sv[c] = sum w^2 rv_c,
/// each taken rows first, (up + 2 mid) + down (variances: (up + 4 mid) + down),
/// then columns the same way, borders replicated. The sharp one adds
/// kSharpCentre (L = 20) times the centre pixel (ac, bc, vc: its own a, b,
/// rv), weights (1 2 1; 2 4 + L 2; 1 2 1) / (16 + L). In exactly this order:
///   broad: A = sa / 16, B = sb / 16, S_c = sv[c], t = 2 sig2 / 256;
///   sharp: As = (sa + L ac) kSharpNorm, Bs = (sb + L bc) kSharpNorm,
///          S_c = (sv[c] + kSharpVarCentre vc[c]) sharp_ratio[c] (kSharpVarCentre = L (8 + L): the
///          centre's weight (4 + L)^2 less the 16 in sv; the ratio 1 for independent pixels),
///          t = 2 sig2 kSharpNorm2;
///   each: c2, u1, u2, q, x, n as above;
///   sig = x_b > 0 and n_b > 0 (the broad estimate is significant; then q_b > 0);
///   N = sig ? n_b : 0, Q = sig ? q_b : 1;
///   sharp = x_s > 0 and n_s Q > N q_s (its margin is larger, compared without a
///   division; it implies n_s > 0, so q_s > 0);
///   where sharp: chroma (As, Bs), confidence sqrt(n_s / q_s);
///   else confidence sqrt(N / Q), chroma (A, B) where sig, else (0, 0) (neutral: no hue).
/// A shadow one pixel wide keeps 7/9 of its chroma in the sharp pooling and
/// 1/2 in the broad one; where the noise is high the broad one, with about
/// 1/3 of its variance, is the significant one: the larger margin over the
/// noise of the two is kept. M2's chroma is the negated one (the
/// complement's hue), so the color check of Algorithm 2 applies unchanged.
///
/// With `lines` (NoiseAware::lines, TwoShotParams::line_pooling), a third
/// estimate: the mean of the three pixels on a line through the centre. A
/// shadow one pixel wide that runs along the line keeps all of its chroma
/// there at a third of a pixel's variance: the matched filter of a thin
/// straight shadow. Of the four lines, horizontal, vertical, down-right
/// (x - 1, y - 1 .. x + 1, y + 1) and up-right (x - 1, y + 1 .. x + 1, y - 1)
/// in that order (LightLines: sums la, lb and lv[c], each (p- + centre) + p+),
/// the one whose chroma sum is the longest, la la + lb lb, is taken (strictly:
/// ties keep the earlier); A = la kLineNorm, B = lb kLineNorm,
/// S_c = lv[c] line_ratio[o][c] (o = 0 for the first two lines, 1 for the diagonals),
/// t = (2 line_sig2()) kLineNorm2, n and q as above. line_sig2() = sig2 + ln 4:
/// under the noise alone the longest of four lines passes m^2 > 2 sig2
/// (chi-square with 2 degrees of freedom, exceeded with probability
/// exp(-sig2)) about four times as often as one line, and 2 ln 4 more on
/// m^2 restores the single test's rate. With (N, Q) the estimate kept so
/// far (where sharp (n_s, q_s), else (N, Q) as above), the line's replaces
/// it where x > 0 and n Q > N q. The confidence is then sqrt(N / Q) of the
/// one kept, its chroma that one's ((0, 0) where none is significant).
struct LightEstimate {
    float a = 0.0f, b = 0.0f, confidence = 0.0f;
};
struct LightLines {
    float la[4] = {}, lb[4] = {}, lv[4][3] = {};
};
inline constexpr float kLineNorm = 1.0f / 3.0f;
inline constexpr float kLineNorm2 = kLineNorm * kLineNorm;
inline constexpr float kSharpCentre = 20.0f;
inline constexpr float kSharpNorm = 1.0f / (16.0f + kSharpCentre);
inline constexpr float kSharpNorm2 = kSharpNorm * kSharpNorm;
inline constexpr float kSharpVarCentre = kSharpCentre * (8.0f + kSharpCentre);
/// light_sharper()'s estimates as integer weights over the 3x3 window
/// ([dy + 1][dx + 1]): the broad pooling, the sharp one (its centre
/// 4 + kSharpCentre) and the three-pixel lines in LightLines' order
/// (horizontal, vertical, down-right, up-right). The noise statistics of
/// the estimates (PoolingRatios: the virtual rig's truth, the calibration,
/// the pair estimate) weigh pixels by these.
enum LightEstimateKind : int { kBroadPooling, kSharpPooling, kRowLine, kColumnLine, kDownLine, kUpLine, kLightEstimates };
inline constexpr int kLightEstimateWeights[kLightEstimates][3][3] = {
    {{1, 2, 1}, {2, 4, 2}, {1, 2, 1}}, {{1, 2, 1}, {2, 24, 2}, {1, 2, 1}}, {{0, 0, 0}, {1, 1, 1}, {0, 0, 0}},
    {{0, 1, 0}, {0, 1, 0}, {0, 1, 0}}, {{1, 0, 0}, {0, 1, 0}, {0, 0, 1}}, {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}}};
static_assert(kLightEstimateWeights[kBroadPooling][0][1] == kPoolTaps[0] * kPoolTaps[1] &&
              kLightEstimateWeights[kBroadPooling][1][1] == kPoolTaps[1] * kPoolTaps[1]);
static_assert(kLightEstimateWeights[kSharpPooling][1][1] == kPoolTaps[1] * kPoolTaps[1] + static_cast<int>(kSharpCentre));
/// The sum of an estimate's squared weights (its variance gain for independent pixels, unnormalized).
constexpr int light_estimate_w2(int kind) {
    int s = 0;
    for (const auto& row : kLightEstimateWeights[kind])
        for (int v : row) s += v * v;
    return s;
}
/// The margin n / q of a chroma (a, b) whose channels' variances are p
/// (the scale t' = 1: t = 2 sig2), 0 where x or q is 0. light_sharper() uses
/// the same n and q without the division.
float light_margin(float a, float b, const float p[3], const NoiseAware& k);
LightEstimate light_sharper(float sa, float sb, const float sv[3], float ac, float bc, const float vc[3],
                            const NoiseAware& k, const LightLines* lines = nullptr);

/// HSV planes of an image plus its hue-saturation plane coordinates.
/// With HsPlane::Hexagon, x and y hold the raw chroma (a, b), v the value
/// (0..255, at least 1) and s the hexagon saturation; h is not filled.
struct HsvPlanes {
    Plane<float> h, s, v, x, y;
    HsPlane model = HsPlane::Hsv;

    /// Converts an 8-bit color image (HSV: bytes scaled by 1/255). Reuses
    /// the planes' buffers when the size is unchanged.
    /// `dark_floor` (8-bit code values): saturation over max(V, floor).
    void compute(ColorView image, HsPlane m = HsPlane::Hsv, float dark_floor = 1.0f);
    /// The planes of `image` divided channel by channel by image + other
    /// (TwoShotParams::normalize), the sum floored at kNormalizeFloor code
    /// values and scaled back to 0..255: n = a * (255 / max(a + b, floor)).
    void compute_normalized(ColorView image, ColorView other, HsPlane m, float dark_floor);
    static constexpr float kNormalizeFloor = 8.0f;
    [[nodiscard]] int width() const { return h.width(); }
    [[nodiscard]] int height() const { return h.height(); }
};

} // namespace rfcam
