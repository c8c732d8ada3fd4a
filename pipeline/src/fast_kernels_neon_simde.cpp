// SPDX-License-Identifier: MIT
// The NEON kernels (simd::Neon, the same source as fast_kernels_neon.cpp) built
// on x86-64 through SIMDe, with SSE4.1 and no AVX: the board's kernels at their
// own 128-bit width, to time them against OpenCV's 128-bit Canny on this machine
// (`rfcam-bench --isa neon-simde`, `neon_vs_canny`). Not chosen by "auto".
#include "fast_kernel.hpp"

namespace rfcam::fast {

const Kernels* neon_simde_kernels() {
    static const Kernels k{"neon-simde", &hs_row<simd::Neon>, &light_row<simd::Neon4>, &sobel_row<simd::Neon>,
                           &direction_row<simd::Neon>, &axis_row<simd::Neon>, &ring8_row<simd::Neon>,
                           &stream_row<simd::Neon>, &stream_fence<simd::Neon>};
    return __builtin_cpu_supports("sse4.1") ? &k : nullptr;
}

} // namespace rfcam::fast
