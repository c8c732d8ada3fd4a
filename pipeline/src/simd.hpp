// SPDX-License-Identifier: MIT
// A small 8-lane float vector layer for the fast extractor: native AVX2 on
// x86-64, NEON intrinsics (pairs of float32x4_t) on aarch64, and a 1-lane
// scalar twin. The kernels are written once against it, so every path does
// the same IEEE operations in the same order and agrees with the scalar
// reference bit for bit (no fused multiply-add anywhere).
#pragma once

#include <cstdint>
#include <cstring>

#if defined(__aarch64__)
#include <arm_neon.h>
#endif
#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace rfcam::simd {
// Internal linkage on purpose: each kernel translation unit is built with its
// own instruction-set flags, so its copies of these inline functions must not
// be merged with another unit's by the linker.
namespace {

/// One lane: the scalar twin (also the tail of every row).
struct Scalar {
    static constexpr int kLanes = 1;
    using F = float;
    using M = bool;
    static F load(const float* p) { return *p; }
    static void store(float* p, F v) { *p = v; }
    static F set(float v) { return v; }
    static F add(F a, F b) { return a + b; }
    static F sub(F a, F b) { return a - b; }
    static F mul(F a, F b) { return a * b; }
    static F div(F a, F b) { return a / b; }
    static F sqrt(F a) { return __builtin_sqrtf(a); }
    static F max(F a, F b) { return a > b ? a : b; }
    static F abs(F a) { return __builtin_fabsf(a); }
    static M gt(F a, F b) { return a > b; }
    static M ge(F a, F b) { return a >= b; }
    static M eq(F a, F b) { return a == b; }
    static M land(M a, M b) { return a && b; }
    static M lor(M a, M b) { return a || b; }
    static M lnot(M a) { return !a; }
    static F select(M m, F a, F b) { return m ? a : b; }
    static bool any(M m) { return m; }
    static M none_mask() { return false; }
    static void load_rgb(const std::uint8_t* p, bool bgr, F& r, F& g, F& b) {
        r = p[bgr ? 2 : 0], g = p[1], b = p[bgr ? 0 : 2];
    }
    static void store_lanes(float* dst, F v) { dst[0] = v; }
    static void store_mask(std::uint32_t* dst, M m) { dst[0] = m ? 1u : 0u; }
};

#if defined(__AVX2__)
/// pshufb masks picking channel c of eight packed pixels: `lo` from the
/// first 16 bytes, `hi` from the last 8 (-1 selects zero).
struct AvxRgbMasks {
    alignas(16) std::int8_t lo[3][16];
    alignas(16) std::int8_t hi[3][16];
};
constexpr AvxRgbMasks make_avx_rgb_masks() {
    AvxRgbMasks m{};
    for (int c = 0; c < 3; ++c) {
        for (int i = 0; i < 16; ++i) m.lo[c][i] = m.hi[c][i] = -1;
        for (int px = 0; px < 8; ++px) {
            const int byte = 3 * px + c;
            if (byte < 16)
                m.lo[c][px] = static_cast<std::int8_t>(byte);
            else
                m.hi[c][px] = static_cast<std::int8_t>(byte - 16);
        }
    }
    return m;
}

/// AVX2: eight floats in one register. Compiled with -mavx2 in its own
/// translation unit and chosen at run time.
struct Avx2 {
    static constexpr int kLanes = 8;
    using F = __m256;
    using M = __m256;
    static F load(const float* p) { return _mm256_loadu_ps(p); }
    static void store(float* p, F v) { _mm256_storeu_ps(p, v); }
    static F set(float v) { return _mm256_set1_ps(v); }
    static F add(F a, F b) { return _mm256_add_ps(a, b); }
    static F sub(F a, F b) { return _mm256_sub_ps(a, b); }
    static F mul(F a, F b) { return _mm256_mul_ps(a, b); }
    static F div(F a, F b) { return _mm256_div_ps(a, b); }
    static F sqrt(F a) { return _mm256_sqrt_ps(a); }
    static F max(F a, F b) { return _mm256_max_ps(a, b); }
    static F abs(F a) { return _mm256_and_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fffffff))); }
    static M gt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GT_OQ); }
    static M ge(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_GE_OQ); }
    static M eq(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_EQ_OQ); }
    static M land(M a, M b) { return _mm256_and_ps(a, b); }
    static M lor(M a, M b) { return _mm256_or_ps(a, b); }
    static M lnot(M a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(-1))); }
    static F select(M m, F a, F b) { return _mm256_blendv_ps(b, a, m); }
    static bool any(M m) { return _mm256_movemask_ps(m) != 0; }
    static M none_mask() { return _mm256_setzero_ps(); }
    static constexpr AvxRgbMasks kMasks = make_avx_rgb_masks();
    /// Eight packed RGB (or BGR) pixels, exactly 24 bytes read.
    static void load_rgb(const std::uint8_t* p, bool bgr, F& r, F& g, F& b) {
        const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
        const __m128i hi = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 16));
        auto channel = [&](int c) {
            const __m128i ml = _mm_load_si128(reinterpret_cast<const __m128i*>(kMasks.lo[c]));
            const __m128i mh = _mm_load_si128(reinterpret_cast<const __m128i*>(kMasks.hi[c]));
            const __m128i v = _mm_or_si128(_mm_shuffle_epi8(lo, ml), _mm_shuffle_epi8(hi, mh));
            return _mm256_cvtepi32_ps(_mm256_cvtepu8_epi32(v));
        };
        r = channel(bgr ? 2 : 0);
        g = channel(1);
        b = channel(bgr ? 0 : 2);
    }
    static void store_lanes(float* dst, F v) { _mm256_storeu_ps(dst, v); }
    static void store_mask(std::uint32_t* dst, M m) {
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), _mm256_srli_epi32(_mm256_castps_si256(m), 31));
    }
};
#endif

#if defined(__aarch64__)
/// NEON: eight floats as two float32x4_t.
struct Neon {
    static constexpr int kLanes = 8;
    struct F {
        float32x4_t a, b;
    };
    struct M {
        uint32x4_t a, b;
    };
    static F load(const float* p) { return {vld1q_f32(p), vld1q_f32(p + 4)}; }
    static void store(float* p, F v) { vst1q_f32(p, v.a), vst1q_f32(p + 4, v.b); }
    static F set(float v) { return {vdupq_n_f32(v), vdupq_n_f32(v)}; }
    static F add(F x, F y) { return {vaddq_f32(x.a, y.a), vaddq_f32(x.b, y.b)}; }
    static F sub(F x, F y) { return {vsubq_f32(x.a, y.a), vsubq_f32(x.b, y.b)}; }
    static F mul(F x, F y) { return {vmulq_f32(x.a, y.a), vmulq_f32(x.b, y.b)}; }
    static F div(F x, F y) { return {vdivq_f32(x.a, y.a), vdivq_f32(x.b, y.b)}; }
    static F sqrt(F x) { return {vsqrtq_f32(x.a), vsqrtq_f32(x.b)}; }
    static F max(F x, F y) { return {vmaxq_f32(x.a, y.a), vmaxq_f32(x.b, y.b)}; }
    static F abs(F x) { return {vabsq_f32(x.a), vabsq_f32(x.b)}; }
    static M gt(F x, F y) { return {vcgtq_f32(x.a, y.a), vcgtq_f32(x.b, y.b)}; }
    static M ge(F x, F y) { return {vcgeq_f32(x.a, y.a), vcgeq_f32(x.b, y.b)}; }
    static M eq(F x, F y) { return {vceqq_f32(x.a, y.a), vceqq_f32(x.b, y.b)}; }
    static M land(M x, M y) { return {vandq_u32(x.a, y.a), vandq_u32(x.b, y.b)}; }
    static M lor(M x, M y) { return {vorrq_u32(x.a, y.a), vorrq_u32(x.b, y.b)}; }
    static M lnot(M x) { return {vmvnq_u32(x.a), vmvnq_u32(x.b)}; }
    static F select(M m, F x, F y) { return {vbslq_f32(m.a, x.a, y.a), vbslq_f32(m.b, x.b, y.b)}; }
    static bool any(M m) { return vmaxvq_u32(vorrq_u32(m.a, m.b)) != 0; }
    static M none_mask() { return {vdupq_n_u32(0), vdupq_n_u32(0)}; }
    static void load_rgb(const std::uint8_t* p, bool bgr, F& r, F& g, F& b) {
        const uint8x8x3_t px = vld3_u8(p); // exactly 24 bytes
        auto to_f = [](uint8x8_t v) {
            const uint16x8_t w = vmovl_u8(v);
            return F{vcvtq_f32_u32(vmovl_u16(vget_low_u16(w))), vcvtq_f32_u32(vmovl_u16(vget_high_u16(w)))};
        };
        r = to_f(px.val[bgr ? 2 : 0]);
        g = to_f(px.val[1]);
        b = to_f(px.val[bgr ? 0 : 2]);
    }
    static void store_lanes(float* dst, F v) { store(dst, v); }
    static void store_mask(std::uint32_t* dst, M m) {
        vst1q_u32(dst, vshrq_n_u32(m.a, 31)), vst1q_u32(dst + 4, vshrq_n_u32(m.b, 31));
    }
};
#endif

} // namespace
} // namespace rfcam::simd
