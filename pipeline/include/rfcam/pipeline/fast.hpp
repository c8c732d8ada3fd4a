// SPDX-License-Identifier: MIT
// The fast two-shot and single-shot extractors: SIMD row kernels (AVX2 on
// x86-64, NEON on aarch64, a scalar twin everywhere) fused over row bands,
// optional threads, no allocation per frame in steady state.
#pragma once

#include "rfcam/pipeline/extractor.hpp"

#include <string>

namespace rfcam {

struct FastOptions {
    int threads = 1;          // row bands processed in parallel (same output for any count)
    bool confidence = true;   // also fill EdgeMap::confidence
    std::string isa = "auto"; // "auto", "avx2", "neon" or "scalar"
};

/// A fast extractor for Method::TwoShot or Method::SingleShot. It computes
/// exactly what the reference computes with hs_plane = hexagon (the
/// trig-free hue-saturation plane), which it requires; null plus `error`
/// otherwise, or when the requested instruction set is not available.
std::unique_ptr<Extractor> make_fast_extractor(Method m, const Rig& rig, const ExtractorParams& params,
                                               const FastOptions& options, std::string& error);

} // namespace rfcam
