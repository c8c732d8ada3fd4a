// SPDX-License-Identifier: MIT
// The camera's colour matrix taken out of its frames before the extractor.
//
// A camera's ISP mixes the sensor's raw channels through a colour correction
// matrix (large negative off-diagonal terms) before its tone curve. The
// noise-aware two-shot method models each channel's noise as its own,
// independent of the others and a function of the channel's level; through
// the matrix a saturated surface's dark channel carries its bright channel's
// shot noise, and the method takes that noise for light (docs/pipeline.md,
// "The ISP's colour matrix"). Where the camera cannot be given the identity
// matrix, ColourUnmixer undoes it: each code is decoded through the tone
// curve, the linear RGB multiplied by the matrix's inverse, and the result
// encoded again. The channels are then the white-balanced raw channels, whose
// noise is independent again.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <array>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam {

/// The tone curve the camera encoded its linear RGB with.
enum class OutputTone {
    Srgb,   // the sRGB transfer function (IEC 61966-2-1)
    Gamma,  // code = 255 x^(1/gamma)
    Linear, // code = 255 x
};

/// The sRGB transfer function: linear x in [0, 1] -> y in [0, 1], and back.
double srgb_encode(double x);
double srgb_decode(double y);
/// A tone curve (Gamma with exponent `gamma`): linear x in [0, 1] -> y in
/// [0, 1], and back; callers clamp and scale to codes.
double tone_encode(OutputTone t, double gamma, double x);
double tone_decode(OutputTone t, double gamma, double y);

using ColourMatrix = std::array<std::array<double, 3>, 3>;

/// The inverse of a 3x3 matrix, its determinant in `det` (all zero where the
/// determinant is 0; callers check it against their own bound).
ColourMatrix colour_matrix_inverse(const ColourMatrix& m, double& det);

/// The colour processing a camera applied to its frames: the matrix from
/// (white-balanced) camera RGB to output linear RGB, and the tone curve.
struct CameraColour {
    ColourMatrix ccm{{{1.0, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}};
    OutputTone tone = OutputTone::Srgb;
    double gamma = 2.2; // OutputTone::Gamma's exponent

    [[nodiscard]] bool identity() const;
    /// Empty, or one line: an entry outside -8..8 or not finite, a matrix
    /// whose determinant is under 1e-3 in magnitude, a gamma outside 0.1..10.
    [[nodiscard]] std::string validate() const;
    /// Linear x in [0, 1] -> code in [0, 255] (unrounded), and back.
    [[nodiscard]] double encode(double x) const;
    [[nodiscard]] double decode(double code) const;
};

/// "srgb", "linear" or "gamma" (the exponent in CameraColour::gamma).
bool parse_output_tone(std::string_view name, OutputTone& out);
const char* output_tone_name(OutputTone t);
/// Nine numbers, row-major, separated by commas: "2.05,-0.75,-0.30,...".
/// Empty on success, else one line saying what is wrong.
std::string parse_colour_matrix(std::string_view text, ColourMatrix& out);

/// Undoes a camera's colour matrix (see the file comment).
class ColourUnmixer {
public:
    /// Builds the tables for `colour`; empty on success, else
    /// CameraColour::validate()'s error.
    std::string configure(const CameraColour& colour);
    /// Whether apply() changes anything (a matrix other than the identity).
    [[nodiscard]] bool active() const { return active_; }
    [[nodiscard]] const CameraColour& colour() const { return colour_; }
    /// out = the frame with the matrix taken out, RGB, in out's buffer (reused
    /// when its size matches). A pixel with any channel at 255 is clipped in
    /// every channel the inverse mixes it into (all three), so it comes out
    /// 255 in all three (the extractor reads a clipped channel as saying
    /// nothing); negative linear values are clipped to code 0.
    void apply(const ColorView& in, ColorImage& out) const;
    /// The same in place (each pixel is read before it is written).
    void apply(ColorImage& image) const { apply(image.view(), image); }

private:
    CameraColour colour_;
    bool active_ = false;
    std::array<float, 256> linear_{};  // code -> linear
    std::array<float, 9> inverse_{};   // ccm^-1, row-major
    std::vector<std::uint8_t> encode_; // linear in [0, 1] at kSteps + 1 points -> rounded code
};

} // namespace rfcam
