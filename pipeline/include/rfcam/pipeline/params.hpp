// SPDX-License-Identifier: MIT
// Parameters of the depth-edge extractors (defaults are the paper's where it gives them).
#pragma once

#include "rfcam/pipeline/noise.hpp"

namespace rfcam {

/// How a pixel is placed on the hue-saturation plane.
enum class HsPlane {
    /// The paper's: OpenCV HSV hue H and saturation S, point S (cos H, sin H).
    Hsv,
    /// Trig-free: the RGB hexagon's chroma coordinates divided by V,
    ///   x = (R - (G + B) / 2) / V,  y = (sqrt(3) / 2) (G - B) / V,
    /// whose angle is the hue (equal to HSV's at multiples of 60 degrees,
    /// within about 1 degree elsewhere) and whose length is a saturation
    /// (HSV's S times 0.87 to 1). Hue checks become dot products.
    Hexagon,
};

/// Sensor noise makes the hue of dark pixels random and their saturation
/// large (chroma over a tiny value). Saturation is taken over
/// max(V, dark_floor) instead of V (8-bit code values; 1 = the plain
/// definition), so pixels darker than the noise read as neutral, which is
/// what the paper's argument for the hue-saturation distance relies on.
inline constexpr float kDefaultDarkFloor = 1.0f;

/// Canny-like hysteresis on edge strength (units: step height of the
/// confidence map across the edge, e.g. 0..2 for the two-shot D_HS).
struct Hysteresis {
    float low = 0.1f;
    float high = 0.25f;
};

/// Method::TwoShot: a group of weak candidates (8-connected, every pixel
/// below `high`) is kept all the same when it looks like the edge of a
/// narrow shadow (docs/pipeline.md, "Chains of weak candidates"). A shadow
/// one pixel wide hides one LED or a few, so its chroma is a fraction of a
/// wide shadow's and its edge rarely reaches `high`; but it runs along the
/// whole edge, and beyond it the light's chroma falls back. Noise makes
/// short, compact groups; a crease between two faces (their orientations
/// give the light different chroma) is long but has no far side: the chroma
/// stays up. So a weak group is kept when
///  - it has at least `min_pixels` pixels (0: the rule is off),
///  - the longer side of its bounding box is at least `elongation` times its
///    pixel count (a line, not a blob; tested below kChainElongatedBelow x
///    min_pixels pixels, so long curved edges are not refused), and
///  - at least `fraction` of its pixels see the drop: on the shadow side of
///    pixel p, along its direction's traversal step s, the confidence falls
///    to under `drop` times its value from one step to the next, within
///    `reach` steps: conf(p + (j + 1) s) < drop conf(p + j s) for some j in
///    1..reach.
/// And a seed reaches across gaps along an edge: besides its 8 neighbours, a
/// candidate up to `bridge_px` pixels away (Chebyshev) belongs to it when the
/// offset lies within kChainBridgeAcrossPx of the tangent line of both
/// pixels' directions and the two directions are within kChainBridgeDeg of
/// each other (0: 8 neighbours only). Chains themselves stay 8-connected.
struct ChainRule {
    int min_pixels = 0;
    float elongation = 0.7f;
    float fraction = 0.95f;
    int reach = 3;
    float drop = 0.7f;
    int bridge_px = 0;
};
inline constexpr int kChainBridgeMaxPx = 4;
inline constexpr double kChainBridgeAcrossPx = 1.0;
inline constexpr double kChainBridgeDeg = 50.0;
inline constexpr int kChainElongatedBelow = 3;

/// Algorithm 1: confidence = saturation of M1; the k pixels before the edge
/// along the traversal must have S > min_saturation and a hue within
/// hue_tolerance_deg of the shadow hue.
struct SingleShotParams {
    HsPlane hs_plane = HsPlane::Hsv;
    float dark_floor = kDefaultDarkFloor;
    int k = 5;
    float min_saturation = 0.3f;
    double hue_tolerance_deg = 45.0;
    Hysteresis hysteresis{0.1f, 0.2f};
};

/// Algorithm 2 (two frames, M1 with hues H and M2 with H + 180).
///
/// Method::TwoShotPaper: confidence = D_HS(M1, M2) (Equation 1); the k
/// pixels before the edge must have hues within hue_tolerance_deg of the
/// shadow hue in M1 and of its complement in M2. hs_plane, normalize and
/// dark_floor apply to it alone.
///
/// Method::TwoShot (the product's default, docs/pipeline.md): the same
/// steps 4-8 on a confidence in units of the sensor's noise. Per channel the
/// light's contrast r = (M1 - M2) / (M1 + M2) (the surface color and the
/// ambient light cancel), pulled toward neutral where M1 + M2 is not well
/// above its noise (r = d s / (s^2 + shrink^2 var_d)); the chroma of r,
/// kept only where its squared length exceeds significance^2 times its
/// noise variance, and debiased: confidence = sqrt(|c|^2 - significance^2 var_c).
/// The color check reads the hue of that chroma, so a shadow is judged by
/// the color of the light, not of the surface, and a pixel whose chroma is
/// not significant has no hue.
struct TwoShotParams {
    HsPlane hs_plane = HsPlane::Hsv;
    /// Divide both frames, channel by channel, by their sum before Equation 1:
    /// M1 + M2 lights every point with the whole hue circle twice (a hue plus
    /// its complement is white), so the sum is the surface color under white
    /// light and M / (M1 + M2) is the color of the light alone. Shadows on
    /// saturated surfaces then keep the hue the color check expects. Not the
    /// paper's Equation 1 alone, so off by default.
    bool normalize = false;
    float dark_floor = kDefaultDarkFloor;
    int k = 1;
    double hue_tolerance_deg = 90.0;
    Hysteresis hysteresis{0.12f, 0.3f};
    /// Method::TwoShot: the sensor's noise (code values of the 8-bit stream).
    NoiseModel noise = NoiseModel::fit(NoiseCurve::default_sensor());
    /// Method::TwoShot: sigmas of its own noise the light's chroma must exceed.
    float significance = 3.0f;
    /// Method::TwoShot: sigmas of noise in M1 + M2 below which a channel's
    /// contrast is pulled to neutral.
    float shrink = 2.0f;
    /// Method::TwoShot: besides the 3x3 poolings, the light's chroma averaged
    /// along the longest of the four three-pixel lines through each pixel,
    /// kept where its margin over its noise is the larger (light_sharper()):
    /// a shadow one pixel wide along an edge keeps its whole chroma at a
    /// third of the noise variance.
    bool line_pooling = true;
    /// Method::TwoShot: weak groups kept as narrow shadows' edges (off here;
    /// on in noise_aware()).
    ChainRule chains;
    /// The ring's chroma as the camera sees it, relative to ideal, fully
    /// saturated LEDs (1): a sensor whose colour filters overlap, or LEDs
    /// whose channels cross-talk, see the ring's hues less saturated, and a
    /// shadow's light chroma shrinks with them. `hysteresis` is in the ideal
    /// ring's units and thresholds() scales it by this. From a calibration,
    /// ring_chroma_from_saturation() of its common saturation (rfcamd), or
    /// the rig file's `ring_chroma`; 0.05..1.
    float ring_chroma = 1.0f;
    /// The hysteresis thresholds the extractor uses: `hysteresis` times ring_chroma.
    [[nodiscard]] Hysteresis thresholds() const {
        return {hysteresis.low * ring_chroma, hysteresis.high * ring_chroma};
    }

    /// Method::TwoShot's defaults: the light's chroma (contrast units) is
    /// about half of Equation 1's distance in a shadow, and the pooled,
    /// significance-tested confidence is 0 wherever nothing is significant,
    /// so lower hysteresis thresholds hold (tuned on `rfcam eval`); the weak
    /// edges of narrow shadows are kept by the chain rule instead of a lower
    /// `high`.
    static TwoShotParams noise_aware() {
        TwoShotParams p;
        p.hs_plane = HsPlane::Hexagon; // its own plane (the light's chroma is a hexagon chroma)
        p.hysteresis = {0.04f, 0.12f};
        p.chains.min_pixels = 8;
        p.chains.bridge_px = 2;
        return p;
    }
};
/// A ring whose LEDs all reach HSV saturation S at a common value (the
/// colour calibration's): its light's chroma over its white, against a ring
/// of fully saturated LEDs, is S / (2 - S) (each LED's chroma is V S, the
/// ring's white N V (1 - S / 2)).
inline float ring_chroma_from_saturation(double s) {
    s = s < 0.0 ? 0.0 : (s > 1.0 ? 1.0 : s);
    return static_cast<float>(s / (2.0 - s));
}

/// Conventional multi-flash (Raskar et al.): ratio images of N flash images
/// after ambient subtraction; no color check.
struct ConventionalParams {
    Hysteresis hysteresis{0.15f, 0.35f};
};

/// Feris et al.'s RGB method: per-channel ratio of the intensity-normalized
/// RGB-flash image and the white-flash image; color check on M1 only.
struct FerisParams {
    int k = 1;
    double hue_tolerance_deg = 90.0;
    Hysteresis hysteresis{0.15f, 0.35f};
};

/// OpenCV Canny on the gray M1 (8-bit thresholds).
struct CannyParams {
    double low = 50.0;
    double high = 150.0;
    int aperture = 3;
};

struct ExtractorParams {
    /// Edge thinning (directional.hpp, gradient_nms) on top of each
    /// direction's NMS, for every method but Canny.
    bool thin = true;
    SingleShotParams single_shot;
    /// Method::TwoShot (noise-aware) and Method::TwoShotPaper (Equation 1).
    TwoShotParams two_shot = TwoShotParams::noise_aware();
    TwoShotParams two_shot_paper;
    ConventionalParams conventional;
    FerisParams feris;
    CannyParams canny;
};

} // namespace rfcam
