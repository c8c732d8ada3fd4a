// SPDX-License-Identifier: MIT
// The fast extractor's kernels on AVX2 (this file alone is built with -mavx2).
#include "fast_kernel.hpp"

namespace rfcam::fast {

const Kernels* avx2_kernels() {
    static const Kernels k{"avx2", &hs_row<simd::Avx2>, &light_row<simd::Avx2>, &sobel_row<simd::Avx2>, &direction_row<simd::Avx2>,
                           &axis_row<simd::Avx2>,
                           &ring8_row<simd::Avx2>, &stream_row<simd::Avx2>,
                           &stream_fence<simd::Avx2>};
    return __builtin_cpu_supports("avx2") ? &k : nullptr;
}

} // namespace rfcam::fast
