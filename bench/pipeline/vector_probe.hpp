// SPDX-License-Identifier: MIT
#pragma once

namespace rfcam::bench {

/// Throughput of `threads` threads running the same vector-arithmetic load
/// at once, over one thread's (median of 5; `threads` is perfect). `wide`:
/// 512-bit vectors on x86-64 (else 256-bit); NEON on aarch64.
double vector_thread_scaling(int threads, bool wide);

} // namespace rfcam::bench
