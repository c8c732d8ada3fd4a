// SPDX-License-Identifier: MIT
// How far this machine's vector units let two threads go: a fixed
// vector-arithmetic load (independent multiply chains, in registers, of the
// widest vectors the fast path uses here) timed on one thread and on all
// threads at once. Where logical CPUs share a core's vector units (SMT
// siblings, or a hypervisor placing vCPUs so), this bounds the thread
// scaling any vector-bound code can show.
#include "vector_probe.hpp"

#include <algorithm>
#include <chrono>
#include <thread>
#include <vector>

#if defined(__x86_64__)
#include <immintrin.h>
#elif defined(__aarch64__)
#include <arm_neon.h>
#endif

namespace rfcam::bench {

namespace {

#if defined(__x86_64__)
__attribute__((target("avx512f"))) float load_avx512(long n) {
    __m512 a[8];
    for (int i = 0; i < 8; ++i) a[i] = _mm512_set1_ps(1.0f + 1e-3f * static_cast<float>(i));
    const __m512 k = _mm512_set1_ps(0.9999999f);
    for (long i = 0; i < n; ++i)
        for (auto& v : a) v = _mm512_mul_ps(v, k);
    alignas(64) float out[16];
    float s = 0;
    for (auto& v : a) {
        _mm512_store_ps(out, v);
        for (float f : out) s += f;
    }
    return s;
}
__attribute__((target("avx2"))) float load_avx2(long n) {
    __m256 a[8];
    for (int i = 0; i < 8; ++i) a[i] = _mm256_set1_ps(1.0f + 1e-3f * static_cast<float>(i));
    const __m256 k = _mm256_set1_ps(0.9999999f);
    for (long i = 0; i < n; ++i)
        for (auto& v : a) v = _mm256_mul_ps(v, k);
    alignas(32) float out[8];
    float s = 0;
    for (auto& v : a) {
        _mm256_store_ps(out, v);
        for (float f : out) s += f;
    }
    return s;
}
#endif

float vector_load(long n, bool wide) {
#if defined(__x86_64__)
    if (wide && __builtin_cpu_supports("avx512f")) return load_avx512(n);
    if (__builtin_cpu_supports("avx2")) return load_avx2(n);
    float s = 1.0f;
    for (long i = 0; i < n; ++i) s *= 0.9999999f;
    return s;
#elif defined(__aarch64__)
    (void)wide;
    float32x4_t a[8];
    for (int i = 0; i < 8; ++i) a[i] = vdupq_n_f32(1.0f + 1e-3f * static_cast<float>(i));
    const float32x4_t k = vdupq_n_f32(0.9999999f);
    for (long i = 0; i < n; ++i)
        for (auto& v : a) v = vmulq_f32(v, k);
    float s = 0;
    for (auto& v : a) s += vaddvq_f32(v);
    return s;
#else
    (void)wide;
    float s = 1.0f;
    for (long i = 0; i < n; ++i) s *= 0.9999999f;
    return s;
#endif
}

} // namespace

double vector_thread_scaling(int threads, bool wide) {
    const long n = 2'000'000;
    volatile float sink = 0;
    auto seconds = [](auto a, auto b) { return std::chrono::duration<double>(b - a).count(); };
    std::vector<double> ratios;
    for (int rep = 0; rep < 5; ++rep) {
        const auto a = std::chrono::steady_clock::now();
        sink = sink + vector_load(n, wide);
        const auto b = std::chrono::steady_clock::now();
        std::vector<std::thread> pool;
        for (int t = 1; t < threads; ++t) pool.emplace_back([&] { sink = sink + vector_load(n, wide); });
        sink = sink + vector_load(n, wide);
        for (auto& t : pool) t.join();
        const auto c = std::chrono::steady_clock::now();
        // The same work per thread: perfect scaling is `threads`.
        ratios.push_back(threads * seconds(a, b) / seconds(b, c));
    }
    std::sort(ratios.begin(), ratios.end());
    return ratios[ratios.size() / 2];
}

} // namespace rfcam::bench
