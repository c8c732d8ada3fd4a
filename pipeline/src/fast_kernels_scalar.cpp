// SPDX-License-Identifier: MIT
// The fast extractor's kernels with one lane: the portable path.
#include "fast_kernel.hpp"

namespace rfcam::fast {

const Kernels& scalar_kernels() {
    static const Kernels k{"scalar", &hs_row<simd::Scalar>, &light_row<simd::Scalar>, &sobel_row<simd::Scalar>, &direction_row<simd::Scalar>,
                           &axis_row<simd::Scalar>,
                           &ring8_row<simd::Scalar>, &stream_row<simd::Scalar>,
                           &stream_fence<simd::Scalar>};
    return k;
}

#if !defined(RFCAM_HAVE_AVX512_KERNELS)
const Kernels* avx512_kernels() { return nullptr; }
#endif
#if !defined(RFCAM_HAVE_AVX2_KERNELS)
const Kernels* avx2_kernels() { return nullptr; }
#endif
#if !defined(__aarch64__)
const Kernels* neon_kernels() { return nullptr; }
#endif
#if !defined(RFCAM_HAVE_NEON_SIMDE_KERNELS)
const Kernels* neon_simde_kernels() { return nullptr; }
#endif

} // namespace rfcam::fast
