// SPDX-License-Identifier: MIT
// The Canny baseline (OpenCV) and a factory covering every method.
#pragma once

#include "rfcam/pipeline/extractor.hpp"

namespace rfcam {

/// cv::Canny on the gray M1; labels 255 at edges, strength 1.
std::unique_ptr<Extractor> make_canny_extractor(const CannyParams& params);

/// Any method: the reference extractors, or Canny.
std::unique_ptr<Extractor> make_extractor(Method m, const Rig& rig, const ExtractorParams& params,
                                          std::string& error);

} // namespace rfcam
