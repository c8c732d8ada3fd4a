// SPDX-License-Identifier: MIT
// The fast extractor's kernels on AVX-512 (this file alone is built with
// -mavx512f -mavx512bw -mavx512dq -mavx512vl -mavx512vbmi).
#include "fast_kernel.hpp"

namespace rfcam::fast {

const Kernels* avx512_kernels() {
    static const Kernels k{"avx512", &hs_row<simd::Avx512>, &light_row<simd::Avx512>, &sobel_row<simd::Avx512>, &direction_row<simd::Avx512>,
                           &axis_row<simd::Avx512>,
                           &ring8_row<simd::Avx512>, &stream_row<simd::Avx512>,
                           &stream_fence<simd::Avx512>};
    const bool cpu = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                     __builtin_cpu_supports("avx512dq") && __builtin_cpu_supports("avx512vl") &&
                     __builtin_cpu_supports("avx512vbmi");
    return cpu ? &k : nullptr;
}

} // namespace rfcam::fast
