// SPDX-License-Identifier: MIT
#include "rfcam/pipeline/colour_matrix.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

namespace rfcam {

namespace {

// Linear [0, 1] in this many steps for the encoding table: a step is 0.05 of
// a code where sRGB is steepest (12.92 x 255 codes per unit near 0).
constexpr int kSteps = 65535;

std::string fmt(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%g", v);
    return b;
}

} // namespace

ColourMatrix colour_matrix_inverse(const ColourMatrix& a, double& det) {
    ColourMatrix r{};
    r[0][0] = a[1][1] * a[2][2] - a[1][2] * a[2][1];
    r[0][1] = a[0][2] * a[2][1] - a[0][1] * a[2][2];
    r[0][2] = a[0][1] * a[1][2] - a[0][2] * a[1][1];
    r[1][0] = a[1][2] * a[2][0] - a[1][0] * a[2][2];
    r[1][1] = a[0][0] * a[2][2] - a[0][2] * a[2][0];
    r[1][2] = a[0][2] * a[1][0] - a[0][0] * a[1][2];
    r[2][0] = a[1][0] * a[2][1] - a[1][1] * a[2][0];
    r[2][1] = a[0][1] * a[2][0] - a[0][0] * a[2][1];
    r[2][2] = a[0][0] * a[1][1] - a[0][1] * a[1][0];
    det = a[0][0] * r[0][0] + a[0][1] * r[1][0] + a[0][2] * r[2][0];
    for (auto& row : r)
        for (double& v : row) v = det != 0.0 ? v / det : 0.0;
    return r;
}

double srgb_encode(double x) { return x <= 0.0031308 ? 12.92 * x : 1.055 * std::pow(x, 1.0 / 2.4) - 0.055; }
double srgb_decode(double y) { return y <= 0.04045 ? y / 12.92 : std::pow((y + 0.055) / 1.055, 2.4); }

bool CameraColour::identity() const {
    for (std::size_t r = 0; r < 3; ++r)
        for (std::size_t c = 0; c < 3; ++c)
            if (ccm[r][c] != (r == c ? 1.0 : 0.0)) return false;
    return true;
}

std::string CameraColour::validate() const {
    for (std::size_t r = 0; r < 3; ++r)
        for (std::size_t c = 0; c < 3; ++c)
            if (!std::isfinite(ccm[r][c]) || ccm[r][c] < -8.0 || ccm[r][c] > 8.0)
                return "colour matrix entry " + std::to_string(r + 1) + "," + std::to_string(c + 1) + " is " +
                       fmt(ccm[r][c]) + " (expected -8..8)";
    double d = 0.0;
    (void)colour_matrix_inverse(ccm, d);
    if (!(std::fabs(d) > 1e-3))
        return "colour matrix is singular (determinant " + fmt(d) + ")";
    if (tone == OutputTone::Gamma && !(gamma >= 0.1 && gamma <= 10.0))
        return "tone gamma is " + fmt(gamma) + " (expected 0.1..10)";
    return {};
}

double tone_encode(OutputTone t, double gamma, double x) {
    if (t == OutputTone::Srgb) return srgb_encode(x);
    if (t == OutputTone::Gamma) return std::pow(x, 1.0 / gamma);
    return x;
}

double tone_decode(OutputTone t, double gamma, double y) {
    if (t == OutputTone::Srgb) return srgb_decode(y);
    if (t == OutputTone::Gamma) return std::pow(y, gamma);
    return y;
}

double CameraColour::encode(double x) const { return 255.0 * tone_encode(tone, gamma, std::clamp(x, 0.0, 1.0)); }

double CameraColour::decode(double code) const { return tone_decode(tone, gamma, std::clamp(code / 255.0, 0.0, 1.0)); }

bool parse_output_tone(std::string_view name, OutputTone& out) {
    if (name == "srgb") return out = OutputTone::Srgb, true;
    if (name == "gamma") return out = OutputTone::Gamma, true;
    if (name == "linear") return out = OutputTone::Linear, true;
    return false;
}

const char* output_tone_name(OutputTone t) {
    switch (t) {
    case OutputTone::Srgb: return "srgb";
    case OutputTone::Gamma: return "gamma";
    case OutputTone::Linear: return "linear";
    }
    return "srgb";
}

std::string parse_colour_matrix(std::string_view text, ColourMatrix& out) {
    ColourMatrix m{};
    std::size_t pos = 0;
    for (int i = 0; i < 9; ++i) {
        const std::size_t end = std::min(text.find(',', pos), text.size());
        const std::string item(text.substr(pos, end - pos));
        char* stop = nullptr;
        const double v = item.empty() ? NAN : std::strtod(item.c_str(), &stop);
        if (item.empty() || stop == item.c_str() || *stop != '\0' || !std::isfinite(v))
            return "colour matrix: entry " + std::to_string(i + 1) + " '" + item +
                   "' is not a number (expected nine numbers, row-major, separated by commas)";
        m[static_cast<std::size_t>(i / 3)][static_cast<std::size_t>(i % 3)] = v;
        if (end == text.size()) {
            if (i != 8)
                return "colour matrix: " + std::to_string(i + 1) +
                       " numbers (expected nine, row-major, separated by commas)";
            pos = end;
        } else {
            pos = end + 1;
        }
    }
    if (pos < text.size() || (!text.empty() && text.back() == ','))
        return "colour matrix: more than nine numbers (expected nine, row-major, separated by commas)";
    out = m;
    return {};
}

std::string ColourUnmixer::configure(const CameraColour& colour) {
    if (auto e = colour.validate(); !e.empty()) return e;
    colour_ = colour;
    active_ = !colour.identity();
    for (int c = 0; c < 256; ++c) linear_[static_cast<std::size_t>(c)] = static_cast<float>(colour.decode(c));
    double det = 0.0;
    const ColourMatrix inv = colour_matrix_inverse(colour.ccm, det);
    for (std::size_t i = 0; i < 9; ++i) inverse_[i] = static_cast<float>(inv[i / 3][i % 3]);
    encode_.resize(kSteps + 1);
    for (int i = 0; i <= kSteps; ++i)
        encode_[static_cast<std::size_t>(i)] =
            static_cast<std::uint8_t>(std::lround(std::clamp(colour.encode(static_cast<double>(i) / kSteps), 0.0, 255.0)));
    return {};
}

void ColourUnmixer::apply(const ColorView& in, ColorImage& out) const {
    if (out.width != in.width || out.height != in.height) out = ColorImage(in.width, in.height);
    const float* k = inverse_.data();
    for (int y = 0; y < in.height; ++y) {
        std::uint8_t* o = out.at(0, y);
        for (int x = 0; x < in.width; ++x, o += 3) {
            std::uint8_t r, g, b;
            in.rgb(x, y, r, g, b);
            if (!active_) {
                o[0] = r, o[1] = g, o[2] = b;
                continue;
            }
            if (r == 255 || g == 255 || b == 255) {
                o[0] = o[1] = o[2] = 255;
                continue;
            }
            const float lr = linear_[r], lg = linear_[g], lb = linear_[b];
            for (int c = 0; c < 3; ++c) {
                const float v = k[3 * c] * lr + k[3 * c + 1] * lg + k[3 * c + 2] * lb;
                const float t = std::clamp(v, 0.0f, 1.0f) * static_cast<float>(kSteps) + 0.5f;
                o[c] = encode_[static_cast<std::size_t>(t)];
            }
        }
    }
}

} // namespace rfcam
