// SPDX-License-Identifier: MIT
// The fast extractor's kernels on NEON (aarch64, where NEON is always present).
#include "fast_kernel.hpp"

namespace rfcam::fast {

const Kernels* neon_kernels() {
    static const Kernels k{"neon", &hs_row<simd::Neon>, &light_row<simd::Neon4>, &sobel_row<simd::Neon>, &direction_row<simd::Neon>,
                           &axis_row<simd::Neon>,
                           &ring8_row<simd::Neon>, &stream_row<simd::Neon>,
                           &stream_fence<simd::Neon>};
    return &k;
}

} // namespace rfcam::fast
