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


namespace rfcam::bench {

namespace {

/// Eight independent multiply chains on vectors of type Vec (GCC vector
/// extensions), compiled into each caller at that caller's instruction set.
template <class Vec> [[gnu::always_inline]] inline float load_of(long n) {
    constexpr int kLanes = sizeof(Vec) / sizeof(float);
    Vec a[8];
    for (int i = 0; i < 8; ++i)
        for (int l = 0; l < kLanes; ++l) a[i][l] = 1.0f + 1e-3f * static_cast<float>(i);
    Vec k;
    for (int l = 0; l < kLanes; ++l) k[l] = 0.9999999f;
    for (long i = 0; i < n; ++i)
        for (auto& v : a) v = v * k;
    float s = 0;
    for (auto& v : a)
        for (int l = 0; l < kLanes; ++l) s += v[l];
    return s;
}

using V16 = float __attribute__((vector_size(64)));
using V8 = float __attribute__((vector_size(32)));
using V4 = float __attribute__((vector_size(16)));

#if defined(__x86_64__)
__attribute__((target("avx512f"))) float load_avx512(long n) { return load_of<V16>(n); }
__attribute__((target("avx2"))) float load_avx2(long n) { return load_of<V8>(n); }
#endif

float vector_load(long n, bool wide) {
#if defined(__x86_64__)
    if (wide && __builtin_cpu_supports("avx512f")) return load_avx512(n);
    if (__builtin_cpu_supports("avx2")) return load_avx2(n);
#endif
    (void)wide;
    return load_of<V4>(n); // SSE2 on x86-64, NEON on aarch64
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
