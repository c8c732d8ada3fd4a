// SPDX-License-Identifier: MIT
// The Canny baseline (OpenCV) and a factory covering every method.
#pragma once

#include "rfcam/pipeline/extractor.hpp"

namespace rfcam {

/// cv::Canny on the gray M1; labels 255 at edges, strength 1.
std::unique_ptr<Extractor> make_canny_extractor(const CannyParams& params);

/// Which implementation make_extractor() builds where there are two.
enum class Implementation {
    Fast,      // the fast path (fast.hpp) where it implements the method, else the reference
    Reference, // the scalar reference (extractor.hpp), the specification
};

/// Any method. Implementation::Fast: the fast path on one thread with the
/// best instruction set here, as rfcamd runs it, where it implements the
/// method (two-shot always; two-shot-paper and single-shot on the hexagon
/// plane); it computes what the reference computes, bit for bit. Otherwise,
/// or with Implementation::Reference, the scalar reference; Canny for
/// Method::Canny. Extractor::implementation() says which one runs.
std::unique_ptr<Extractor> make_extractor(Method m, const Rig& rig, const ExtractorParams& params,
                                          std::string& error, Implementation impl = Implementation::Fast);

} // namespace rfcam
