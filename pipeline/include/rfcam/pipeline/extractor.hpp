// SPDX-License-Identifier: MIT
// Depth-edge extractors behind one interface: the paper's single- and two-shot
// methods and the baselines (conventional multi-flash, Feris RGB, Canny).
//
// Output label map: 0 for no edge, k (1..N) for a depth edge attributed to
// LED k-1. The label's LED lies on the SHADOW side of the edge: its image
// direction u is the edge's outward normal, pointing from the edge pixel
// (the first pixel of the occluding, nearer object) across the discontinuity
// into the shadow beside it. That shadow is lit by the half of the ring
// centred on this LED (the other half is hidden by the object), so it takes
// this LED's hue: the paper's "color of the light source that contributed the
// most". Every method labels by this rule, so labels compare across methods.
#pragma once

#include "rfcam/pipeline/image.hpp"
#include "rfcam/pipeline/params.hpp"
#include "rfcam/pipeline/rig.hpp"

#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam {

/// TwoShot: the noise-aware two-shot extractor (the product's default);
/// TwoShotPaper: Algorithm 2 with the paper's Equation 1.
enum class Method { TwoShot, TwoShotPaper, SingleShot, Conventional, Feris, Canny };

/// "two-shot", "two-shot-paper", "single-shot", "conventional", "feris", "canny".
std::string_view method_name(Method m);
bool parse_method(std::string_view name, Method& out);
inline constexpr Method kAllMethods[] = {Method::TwoShot, Method::TwoShotPaper, Method::SingleShot,
                                         Method::Conventional, Method::Feris, Method::Canny};
/// Methods that take M1 and M2.
constexpr bool is_two_shot(Method m) { return m == Method::TwoShot || m == Method::TwoShotPaper; }
/// "two-shot, two-shot-paper, single-shot, conventional, feris, canny".
std::string method_names();

/// The images a method may use; each method checks for the ones it needs.
struct Frames {
    ColorView m1;                  // hues H (Feris: the RGB flash image)
    ColorView m2;                  // hues H-bar (two-shot)
    ColorView white;               // all LEDs white (Feris)
    ColorView ambient;             // no LED on (conventional, optional)
    std::vector<ColorView> flashes; // LED i alone in white, in LED order (conventional)
};

struct EdgeMap {
    Plane<std::uint8_t> labels; // 0 none, k = LED k-1 (Canny: 255)
    Plane<float> strength;      // step height of the confidence at edge pixels, 0 elsewhere
    Plane<float> confidence;    // the shadow confidence map the edges were found in
};

class Extractor {
public:
    virtual ~Extractor() = default;
    [[nodiscard]] virtual Method method() const = 0;
    /// Which implementation runs ("reference", "fast-avx2", ...).
    [[nodiscard]] virtual std::string implementation() const { return "reference"; }
    /// Extracts depth edges. Returns an empty string on success, otherwise
    /// what is wrong with the inputs (then `out` is unspecified).
    virtual std::string extract(const Frames& in, EdgeMap& out) = 0;
};

/// The scalar reference implementation of every method but Canny (which
/// lives in rfcam_pipeline_cv, see canny.hpp). Returns null for Canny or an
/// invalid rig; `error` says why.
std::unique_ptr<Extractor> make_reference_extractor(Method m, const Rig& rig,
                                                    const ExtractorParams& params, std::string& error);

} // namespace rfcam
