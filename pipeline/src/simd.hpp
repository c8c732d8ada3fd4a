// SPDX-License-Identifier: MIT
// A small float vector layer for the fast extractor: 16 lanes on AVX-512
// and 8 on AVX2 (x86-64, chosen at run time), 8 as pairs of float32x4_t on
// NEON (aarch64; 4 in single registers, Neon4, where a pair's values would
// not fit the registers), and a 1-lane scalar twin. The kernels are written once against it, so every path does
// the same IEEE operations in the same order and agrees with the scalar
// reference bit for bit (no fused multiply-add anywhere).
#pragma once

#include <cstdint>
#include <cstring>

#if defined(__aarch64__)
#include <arm_neon.h>
#elif defined(RFCAM_NEON_SIMDE)
// The NEON source built on x86-64 through SIMDe (128-bit SSE4.1): the
// board's kernels timed at their own width on a machine without NEON.
// The kernels never see NaN and convert only values in range (0..255), so
// SIMDe may map vmaxq/vcvtq to the single SSE instruction, as on the board.
#define SIMDE_ENABLE_NATIVE_ALIASES
#define SIMDE_FAST_NANS
#define SIMDE_FAST_CONVERSION_RANGE
#include <simde/arm/neon.h>
#endif
#if defined(__AVX2__) || defined(__AVX512F__)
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
    static F neg(F a) { return -a; }
    static M lt(F a, F b) { return a < b; }
    static M le(F a, F b) { return a <= b; }
    static std::uint32_t bits(M m) { return m ? 1u : 0u; }
    static M from_bits(std::uint32_t b) { return (b & 1u) != 0; }
    /// Writes base + l for every lane l of m, in order, at dst (which has
    /// room for kLanes entries) and returns how many.
    static int compress_index(int* dst, M m, int base) {
        dst[0] = base;
        return m ? 1 : 0;
    }
    /// p[l] |= v[l] for the lanes' small non-negative integer values.
    static void store_u8_or(std::uint8_t* p, F v) { p[0] = static_cast<std::uint8_t>(p[0] | static_cast<std::uint8_t>(v)); }
    /// Lanes 0 .. n-1 (n may exceed kLanes).
    static M first_lanes(int n) { return n > 0; }
    // m & (a OP b): one masked compare on AVX-512.
    static M gt_and(M m, F a, F b) { return land(m, gt(a, b)); }
    static M ge_and(M m, F a, F b) { return land(m, ge(a, b)); }
    static M lt_and(M m, F a, F b) { return land(m, lt(a, b)); }
    static M le_and(M m, F a, F b) { return land(m, le(a, b)); }

};

#if defined(__AVX2__) || (defined(RFCAM_NEON_SIMDE) && !defined(__aarch64__))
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

#endif

#if defined(__AVX2__)
/// For each 8-lane mask, its set lanes in order, 3 bits each.
struct CompressOrder {
    std::uint32_t order[256];
};
constexpr CompressOrder make_compress_order() {
    CompressOrder c{};
    for (std::uint32_t b = 0; b < 256; ++b) {
        std::uint32_t o = 0;
        int n = 0;
        for (std::uint32_t l = 0; l < 8; ++l)
            if (b & (1u << l)) o |= l << (3 * n++);
        c.order[b] = o;
    }
    return c;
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
    static M land(M a, M b) { return _mm256_and_ps(a, b); }
    static M lor(M a, M b) { return _mm256_or_ps(a, b); }
    static M lnot(M a) { return _mm256_xor_ps(a, _mm256_castsi256_ps(_mm256_set1_epi32(-1))); }
    static F select(M m, F a, F b) { return _mm256_blendv_ps(b, a, m); }
    static bool any(M m) { return _mm256_movemask_ps(m) != 0; }
    static M none_mask() { return _mm256_setzero_ps(); }
    static constexpr AvxRgbMasks kMasks = make_avx_rgb_masks();
    static constexpr CompressOrder kCompressOrder = make_compress_order();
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
    static F neg(F a) { return _mm256_xor_ps(a, _mm256_set1_ps(-0.0f)); }
    static M lt(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LT_OQ); }
    static M le(F a, F b) { return _mm256_cmp_ps(a, b, _CMP_LE_OQ); }
    // m & (a OP b): one masked compare on AVX-512.
    static M gt_and(M m, F a, F b) { return land(m, gt(a, b)); }
    static M ge_and(M m, F a, F b) { return land(m, ge(a, b)); }
    static M lt_and(M m, F a, F b) { return land(m, lt(a, b)); }
    static M le_and(M m, F a, F b) { return land(m, le(a, b)); }
    static std::uint32_t bits(M m) { return static_cast<std::uint32_t>(_mm256_movemask_ps(m)); }
    static M from_bits(std::uint32_t b) {
        const __m256i lane = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
        const __m256i v = _mm256_and_si256(_mm256_set1_epi32(static_cast<int>(b)), lane);
        return _mm256_castsi256_ps(_mm256_cmpeq_epi32(v, lane));
    }
    static int compress_index(int* dst, M m, int base) {
        const std::uint32_t b = bits(m);
        const std::uint32_t order = kCompressOrder.order[b];
        const __m256i shift = _mm256_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21);
        const __m256i idx = _mm256_and_si256(_mm256_srlv_epi32(_mm256_set1_epi32(static_cast<int>(order)), shift),
                                             _mm256_set1_epi32(7));
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst), _mm256_add_epi32(idx, _mm256_set1_epi32(base)));
        return __builtin_popcount(b);
    }
    /// Non-temporal store to a 32-byte aligned address; fence() orders them.
    static void stream(float* p, F v) { _mm256_stream_ps(p, v); }
    static void fence() { _mm_sfence(); }
    static void store_u8_or(std::uint8_t* p, F v) {
        const __m256i i = _mm256_cvttps_epi32(v);
        const __m128i w16 = _mm_packus_epi32(_mm256_castsi256_si128(i), _mm256_extracti128_si256(i, 1));
        const __m128i b8 = _mm_packus_epi16(w16, w16);
        const __m128i old = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p));
        _mm_storel_epi64(reinterpret_cast<__m128i*>(p), _mm_or_si128(old, b8));
    }
    static M first_lanes(int n) {
        return _mm256_castsi256_ps(_mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)));
    }
};
#endif

#if defined(__AVX512F__)
/// vpermb indices moving channel c of sixteen packed pixels into the low
/// byte of dword i (the other bytes are zeroed by the mask).
struct Avx512RgbIndex {
    alignas(64) std::uint8_t idx[3][64];
};
constexpr Avx512RgbIndex make_avx512_rgb_index() {
    Avx512RgbIndex m{};
    for (int c = 0; c < 3; ++c)
        for (int i = 0; i < 64; ++i) m.idx[c][i] = static_cast<std::uint8_t>(i % 4 == 0 ? 3 * (i / 4) + c : 0);
    return m;
}

/// AVX-512 (F, BW, DQ, VL, VBMI): sixteen floats in one register, lane
/// masks in mask registers. Compiled with those flags in its own translation
/// unit and chosen at run time.
struct Avx512 {
    static constexpr int kLanes = 16;
    using F = __m512;
    using M = __mmask16;
    static F load(const float* p) { return _mm512_loadu_ps(p); }
    static void store(float* p, F v) { _mm512_storeu_ps(p, v); }
    static F set(float v) { return _mm512_set1_ps(v); }
    static F add(F a, F b) { return _mm512_add_ps(a, b); }
    static F sub(F a, F b) { return _mm512_sub_ps(a, b); }
    static F mul(F a, F b) { return _mm512_mul_ps(a, b); }
    static F div(F a, F b) { return _mm512_div_ps(a, b); }
    static F sqrt(F a) { return _mm512_sqrt_ps(a); }
    static F max(F a, F b) { return _mm512_max_ps(a, b); }
    static F abs(F a) { return _mm512_abs_ps(a); }
    static F neg(F a) { return _mm512_castsi512_ps(_mm512_xor_si512(_mm512_castps_si512(a), _mm512_set1_epi32(INT32_MIN))); }
    static M gt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GT_OQ); }
    static M ge(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_GE_OQ); }
    static M lt(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LT_OQ); }
    static M le(F a, F b) { return _mm512_cmp_ps_mask(a, b, _CMP_LE_OQ); }
    static M land(M a, M b) { return static_cast<M>(a & b); }
    static M lor(M a, M b) { return static_cast<M>(a | b); }
    static M lnot(M a) { return static_cast<M>(~a); }
    static F select(M m, F a, F b) { return _mm512_mask_blend_ps(m, b, a); }
    static bool any(M m) { return m != 0; }
    static M none_mask() { return 0; }
    static std::uint32_t bits(M m) { return m; }
    static M from_bits(std::uint32_t b) { return static_cast<M>(b); }
    static int compress_index(int* dst, M m, int base) {
        const __m512i idx = _mm512_add_epi32(_mm512_set1_epi32(base),
                                             _mm512_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15));
        // The register form: the memory form of vpcompressd is microcoded on AMD.
        _mm512_storeu_si512(dst, _mm512_maskz_compress_epi32(m, idx));
        return __builtin_popcount(m);
    }
    /// Non-temporal store to a 64-byte aligned address; fence() orders them.
    static void stream(float* p, F v) { _mm512_stream_ps(p, v); }
    static void fence() { _mm_sfence(); }
    static void store_u8_or(std::uint8_t* p, F v) {
        const __m128i b = _mm512_cvtepi32_epi8(_mm512_cvttps_epi32(v));
        const __m128i old = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(p), _mm_or_si128(old, b));
    }
    static M gt_and(M m, F a, F b) { return _mm512_mask_cmp_ps_mask(m, a, b, _CMP_GT_OQ); }
    static M ge_and(M m, F a, F b) { return _mm512_mask_cmp_ps_mask(m, a, b, _CMP_GE_OQ); }
    static M lt_and(M m, F a, F b) { return _mm512_mask_cmp_ps_mask(m, a, b, _CMP_LT_OQ); }
    static M le_and(M m, F a, F b) { return _mm512_mask_cmp_ps_mask(m, a, b, _CMP_LE_OQ); }
    static M first_lanes(int n) { return n >= 16 ? M(0xffff) : static_cast<M>((1u << (n > 0 ? n : 0)) - 1u); }
    static constexpr Avx512RgbIndex kIndex = make_avx512_rgb_index();
    /// Sixteen packed RGB (or BGR) pixels, exactly 48 bytes read (32 + 16:
    /// a masked byte load is several times slower here).
    static void load_rgb(const std::uint8_t* p, bool bgr, F& r, F& g, F& b) {
        const __m256i lo = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
        const __m128i hi = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p + 32));
        const __m512i v = _mm512_inserti64x2(_mm512_castsi256_si512(lo), hi, 2);
        auto channel = [&](int c) {
            const __m512i idx = _mm512_load_si512(kIndex.idx[c]);
            return _mm512_cvtepi32_ps(_mm512_maskz_permutexvar_epi8(0x1111111111111111ull, idx, v));
        };
        r = channel(bgr ? 2 : 0);
        g = channel(1);
        b = channel(bgr ? 0 : 2);
    }
    static void store_lanes(float* dst, F v) { _mm512_storeu_ps(dst, v); }
};
#endif

#if defined(RFCAM_NEON_SIMDE) && !defined(__aarch64__)
// A64's vector divide and square root, absent from SIMDe 0.7: the SSE
// instructions (IEEE, as on the board).
inline float32x4_t vdivq_f32(float32x4_t a, float32x4_t b) {
    return simde_float32x4_from_m128(_mm_div_ps(simde_float32x4_to_m128(a), simde_float32x4_to_m128(b)));
}
inline float32x4_t vsqrtq_f32(float32x4_t a) {
    return simde_float32x4_from_m128(_mm_sqrt_ps(simde_float32x4_to_m128(a)));
}
/// LD3 of eight RGB pixels (one instruction on the board), as three pshufb
/// pairs: SIMDe 0.7's vld3_u8 is a loop of 24 byte moves, which timed the
/// emulation rather than the kernels. Exactly 24 bytes read.
inline uint8x8x3_t ld3_u8(const std::uint8_t* p) {
    static constexpr AvxRgbMasks kMasks = make_avx_rgb_masks();
    const __m128i lo = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
    const __m128i hi = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(p + 16));
    uint8x8x3_t out;
    for (int c = 0; c < 3; ++c) {
        const __m128i ml = _mm_load_si128(reinterpret_cast<const __m128i*>(kMasks.lo[c]));
        const __m128i mh = _mm_load_si128(reinterpret_cast<const __m128i*>(kMasks.hi[c]));
        out.val[c] = vget_low_u8(simde_uint8x16_from_m128i(_mm_or_si128(_mm_shuffle_epi8(lo, ml), _mm_shuffle_epi8(hi, mh))));
    }
    return out;
}
#elif defined(__aarch64__)
inline uint8x8x3_t ld3_u8(const std::uint8_t* p) { return vld3_u8(p); }
#endif

#if defined(__aarch64__) || defined(RFCAM_NEON_SIMDE)
/// NEON, one float32x4_t: for the kernels with the most values live at once
/// (light_row(), and hs_row()'s light per half of Neon's pair), whose
/// eight-lane pairs would not fit the 32 registers and spill to the stack.
/// The same operations lane by lane.
struct Neon4 {
    static constexpr int kLanes = 4;
    using F = float32x4_t;
    using M = uint32x4_t;
    static F load(const float* p) { return vld1q_f32(p); }
    static void store(float* p, F v) { vst1q_f32(p, v); }
    static F set(float v) { return vdupq_n_f32(v); }
    static F add(F x, F y) { return vaddq_f32(x, y); }
    static F sub(F x, F y) { return vsubq_f32(x, y); }
    static F mul(F x, F y) { return vmulq_f32(x, y); }
    static F div(F x, F y) { return vdivq_f32(x, y); }
    static F sqrt(F x) { return vsqrtq_f32(x); }
    static F max(F x, F y) { return vmaxq_f32(x, y); }
    static F abs(F x) { return vabsq_f32(x); }
    static M gt(F x, F y) { return vcgtq_f32(x, y); }
    static M ge(F x, F y) { return vcgeq_f32(x, y); }
    static M land(M x, M y) { return vandq_u32(x, y); }
    static M lor(M x, M y) { return vorrq_u32(x, y); }
    static M lnot(M x) { return vmvnq_u32(x); }
    static F select(M m, F x, F y) { return vbslq_f32(m, x, y); }
    static bool any(M m) { return vmaxvq_u32(m) != 0; }
    static M none_mask() { return vdupq_n_u32(0); }
};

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
    static M land(M x, M y) { return {vandq_u32(x.a, y.a), vandq_u32(x.b, y.b)}; }
    static M lor(M x, M y) { return {vorrq_u32(x.a, y.a), vorrq_u32(x.b, y.b)}; }
    static M lnot(M x) { return {vmvnq_u32(x.a), vmvnq_u32(x.b)}; }
    static F select(M m, F x, F y) { return {vbslq_f32(m.a, x.a, y.a), vbslq_f32(m.b, x.b, y.b)}; }
    static bool any(M m) { return vmaxvq_u32(vorrq_u32(m.a, m.b)) != 0; }
    static M none_mask() { return {vdupq_n_u32(0), vdupq_n_u32(0)}; }
    static void load_rgb(const std::uint8_t* p, bool bgr, F& r, F& g, F& b) {
        const uint8x8x3_t px = ld3_u8(p); // exactly 24 bytes
        auto to_f = [](uint8x8_t v) {
            // Bytes widen to non-negative int32: the signed conversion is
            // exact and as fast as the unsigned one on NEON (SSE, under
            // SIMDe, has only the signed one).
            const int16x8_t w = vreinterpretq_s16_u16(vmovl_u8(v));
            return F{vcvtq_f32_s32(vmovl_s16(vget_low_s16(w))), vcvtq_f32_s32(vmovl_s16(vget_high_s16(w)))};
        };
        r = to_f(px.val[bgr ? 2 : 0]);
        g = to_f(px.val[1]);
        b = to_f(px.val[bgr ? 0 : 2]);
    }
    /// The same 8 pixels as load_rgb(), per channel (R, G, B) as two halves
    /// of 4 lanes: m[half][channel].
    using Half = Neon4;
    static void load_rgb_halves(const std::uint8_t* p, bool bgr, float32x4_t m[2][3]) {
        F r, g, b;
        load_rgb(p, bgr, r, g, b);
        m[0][0] = r.a, m[1][0] = r.b, m[0][1] = g.a, m[1][1] = g.b, m[0][2] = b.a, m[1][2] = b.b;
    }
    static void store_lanes(float* dst, F v) { store(dst, v); }
    static F neg(F x) { return {vnegq_f32(x.a), vnegq_f32(x.b)}; }
    static M lt(F x, F y) { return {vcltq_f32(x.a, y.a), vcltq_f32(x.b, y.b)}; }
    static M le(F x, F y) { return {vcleq_f32(x.a, y.a), vcleq_f32(x.b, y.b)}; }
    // m & (a OP b): one masked compare on AVX-512.
    static M gt_and(M m, F a, F b) { return land(m, gt(a, b)); }
    static M ge_and(M m, F a, F b) { return land(m, ge(a, b)); }
    static M lt_and(M m, F a, F b) { return land(m, lt(a, b)); }
    static M le_and(M m, F a, F b) { return land(m, le(a, b)); }
    static std::uint32_t bits(M m) {
        static constexpr std::uint32_t lo[4] = {1, 2, 4, 8}, hi[4] = {16, 32, 64, 128};
        return vaddvq_u32(vandq_u32(m.a, vld1q_u32(lo))) + vaddvq_u32(vandq_u32(m.b, vld1q_u32(hi)));
    }
    static M from_bits(std::uint32_t b) {
        static constexpr std::uint32_t lo[4] = {1, 2, 4, 8}, hi[4] = {16, 32, 64, 128};
        const uint32x4_t v = vdupq_n_u32(b);
        return {vtstq_u32(v, vld1q_u32(lo)), vtstq_u32(v, vld1q_u32(hi))};
    }
    static int compress_index(int* dst, M m, int base) {
        int n = 0;
        for (std::uint32_t t = bits(m); t; t &= t - 1) dst[n++] = base + __builtin_ctz(t);
        return n;
    }
    static void store_u8_or(std::uint8_t* p, F v) {
        // Labels 0..255: the signed conversion gives the same integers.
        const int16x8_t w16 = vcombine_s16(vmovn_s32(vcvtq_s32_f32(v.a)), vmovn_s32(vcvtq_s32_f32(v.b)));
        vst1_u8(p, vorr_u8(vld1_u8(p), vmovn_u16(vreinterpretq_u16_s16(w16))));
    }
    static M first_lanes(int n) {
        static constexpr std::int32_t lo[4] = {0, 1, 2, 3}, hi[4] = {4, 5, 6, 7};
        const int32x4_t nn = vdupq_n_s32(n);
        return {vcgtq_s32(nn, vld1q_s32(lo)), vcgtq_s32(nn, vld1q_s32(hi))};
    }
};
#endif

} // namespace
} // namespace rfcam::simd
