// SPDX-License-Identifier: MIT
// rfcam-bench: times the extractors on the same 1024x768 frames in one run
// and prints one JSON object with medians (ms) and ratios against baselines
// measured in the same run (fast two-shot vs OpenCV Canny and vs the
// reference), plus the bytes the fast path allocates per frame in steady state.
//
// Frames: the virtual rig's `bin` scene (host build); in the pipeline-only
// cross build, a hand-built noisy scene (tests/pipeline/synthetic.hpp).
#include "rfcam/pipeline/extractor.hpp"
#include "rfcam/pipeline/fast.hpp"
#include "rfcam/pipeline/noise.hpp"
#include "vector_probe.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <new>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#if defined(RFCAM_BENCH_HAVE_RIG)
#include "rfcam/rig/capture.hpp"
#else
#include "pipeline/synthetic.hpp"
#endif
#if defined(RFCAM_BENCH_HAVE_OPENCV)
#include <opencv2/core/utility.hpp>
#include <opencv2/imgproc.hpp>
#endif

// Every allocation of the process is counted, so steady-state frames can be
// shown to allocate nothing.
namespace {
std::atomic<std::size_t> g_allocated_bytes{0};
std::atomic<std::size_t> g_allocations{0};
} // namespace

void* operator new(std::size_t n) {
    g_allocated_bytes += n;
    ++g_allocations;
    if (void* p = std::malloc(n ? n : 1)) return p;
    throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
// Not inlined: where gcc inlines them next to an inlined operator new it
// takes the free() for a mismatched deallocation.
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

using namespace rfcam;

namespace {

/// The median of v (-1 when empty).
double median(std::vector<double> v) {
    if (v.empty()) return -1.0;
    std::sort(v.begin(), v.end());
    return v[v.size() / 2];
}

double median_ms(int runs, const std::function<void()>& f) {
    std::vector<double> t;
    for (int i = 0; i < runs; ++i) {
        const auto a = std::chrono::steady_clock::now();
        f();
        t.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    }
    return median(std::move(t));
}

struct Input {
    ColorImage m1, m2;
    std::string source;
    /// --demosaic: the camera's noise curve, with its pooling ratios (the
    /// two-shot extractors are given it; otherwise the default sensor's).
    NoiseCurve noise;
};

std::string make_frames(int w, int h, const std::string& scene, bool demosaic, Input& in) {
#if defined(RFCAM_BENCH_HAVE_RIG)
    sim::SimConfig cfg = sim::default_config(scene, 1, 8);
    cfg.sensor.demosaic = demosaic;
    cfg.scene.width = w;
    cfg.scene.height = h;
    cfg.scene.size_given = true;
    sim::CaptureSet cap;
    sim::CaptureOptions opt;
    opt.flashes = opt.white = opt.ambient = false;
    if (auto err = sim::render_capture_set(cfg, cap, opt); !err.empty()) return err;
    in.m1 = std::move(cap.m1);
    in.m2 = std::move(cap.m2);
    in.source = "virtual rig, " + scene + " scene" + (demosaic ? ", demosaiced" : "");
    if (demosaic) in.noise = cap.noise;
#else
    (void)scene;
    if (demosaic) return "--demosaic needs the virtual rig (host build)";
    const Rig rig = Rig::regular(8);
    test::SceneSpec s;
    s.width = w;
    s.height = h;
    s.shadow_px = 8;
    s.ambient = 0.1;
    s.occluder = test::Polygon::regular({w / 2.0 + 0.3, h / 2.0 + 0.3}, h / 3.0, 8, 10.0);
    in.m1 = test::render(s, rig, 0.0);
    in.m2 = test::render(s, rig, 180.0);
    std::mt19937 rng(1);
    std::normal_distribution<double> noise(0.0, 2.0);
    for (ColorImage* im : {&in.m1, &in.m2})
        for (auto& v : im->pixels) v = static_cast<std::uint8_t>(std::clamp(v + noise(rng), 0.0, 255.0));
    in.source = "hand-built octagon scene with noise";
#endif
    return {};
}

/// --repeat: n frames of one extractor on one thread (the noise-aware two-shot,
/// or OpenCV's Canny on the gray M1), for counting instructions from outside.
int repeat(const std::string& kernel, int n, const Rig& rig, const Frames& f, [[maybe_unused]] Input& in) {
    if (n < 1) {
        std::fprintf(stderr, "rfcam-bench: --repeat needs a frame count >= 1\n");
        return 2;
    }
    if (kernel == "canny") {
#if defined(RFCAM_BENCH_HAVE_OPENCV)
        cv::setNumThreads(1);
        const cv::Mat rgb(in.m1.height, in.m1.width, CV_8UC3, in.m1.pixels.data());
        cv::Mat gray, edges;
        cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
        for (int i = 0; i < n; ++i) cv::Canny(gray, edges, 50, 150, 3);
        return 0;
#else
        std::fprintf(stderr, "rfcam-bench: this build has no OpenCV\n");
        return 1;
#endif
    }
    ExtractorParams hex;
    if (!in.noise.empty()) hex.two_shot.noise = NoiseModel::fit(in.noise);
    FastOptions o;
    o.isa = kernel;
    std::string err;
    auto ex = make_fast_extractor(Method::TwoShot, rig, hex, o, err);
    if (!ex) {
        std::fprintf(stderr, "rfcam-bench: %s\n", err.c_str());
        return 1;
    }
    EdgeMap out;
    for (int i = 0; i < n; ++i)
        if (auto x = ex->extract(f, out); !x.empty()) {
            std::fprintf(stderr, "rfcam-bench: %s\n", x.c_str());
            return 1;
        }
    return 0;
}

} // namespace

int main(int argc, char** argv) {
    bool quick = false;
    int w = 1024, h = 768;
    std::string isa = "auto";
    std::string scene = "bin"; // a virtual-rig scene (host build)
    bool demosaic = false;     // through the rig's RGGB mosaic and bilinear demosaic, its noise curve given
    // --repeat KERNEL N: only N frames of one extractor ("neon-simde", "avx2",
    // ..., or "canny"), nothing printed: for `perf stat` instruction counts.
    std::string repeat_kernel;
    int repeat_n = 0;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) {
            quick = true;
        } else if (!std::strcmp(argv[i], "--size") && i + 1 < argc && std::sscanf(argv[i + 1], "%dx%d", &w, &h) == 2) {
            ++i;
        } else if (!std::strcmp(argv[i], "--isa") && i + 1 < argc) {
            isa = argv[++i];
        } else if (!std::strcmp(argv[i], "--scene") && i + 1 < argc) {
            scene = argv[++i];
        } else if (!std::strcmp(argv[i], "--demosaic")) {
            demosaic = true;
        } else if (!std::strcmp(argv[i], "--repeat") && i + 2 < argc) {
            repeat_kernel = argv[++i];
            repeat_n = std::atoi(argv[++i]);
        } else {
            std::fprintf(stderr, "usage: rfcam-bench [--quick] [--size WxH] [--isa auto|avx512|avx2|neon|neon-simde|scalar] [--scene NAME] [--demosaic] [--repeat KERNEL|canny N]\n");
            return 2;
        }
    }
    if (w < 16 || h < 16 || w > 4096 || h > 4096) {
        std::fprintf(stderr, "rfcam-bench: --size must be within 16x16 .. 4096x4096\n");
        return 2;
    }
    Input in;
    if (auto err = make_frames(w, h, scene, demosaic, in); !err.empty()) {
        std::fprintf(stderr, "rfcam-bench: %s\n", err.c_str());
        return 1;
    }
    const Rig rig = Rig::regular(8);
    Frames f;
    f.m1 = in.m1.view();
    f.m2 = in.m2.view();
    if (!repeat_kernel.empty()) return repeat(repeat_kernel, repeat_n, rig, f, in);
    const int ref_runs = quick ? 3 : 9, fast_runs = quick ? 21 : 101;
    const int threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));

    // Timed: the noise-aware two-shot (the product's method) and, in the same
    // rounds, the paper's Equation 1 on the hexagon plane (the fast path's
    // method before it).
    ExtractorParams hsv, hex;
    if (!in.noise.empty()) hsv.two_shot.noise = hex.two_shot.noise = NoiseModel::fit(in.noise);
    hex.two_shot_paper.hs_plane = HsPlane::Hexagon;
    hex.single_shot.hs_plane = HsPlane::Hexagon;
    std::string err;
    auto ref_na = make_reference_extractor(Method::TwoShot, rig, hex, err);
    auto ref_hsv = make_reference_extractor(Method::TwoShotPaper, rig, hsv, err);
    auto ref_hex = make_reference_extractor(Method::TwoShotPaper, rig, hex, err);
    FastOptions one;
    one.confidence = true;
    one.isa = isa;
    FastOptions all = one;
    all.threads = threads;
    auto fast1 = make_fast_extractor(Method::TwoShot, rig, hex, one, err);
    auto fastn = make_fast_extractor(Method::TwoShot, rig, hex, all, err);
    auto fast_ss = make_fast_extractor(Method::SingleShot, rig, hex, one, err);
    auto fast_paper = make_fast_extractor(Method::TwoShotPaper, rig, hex, one, err);
    // The board's NEON kernels at their own width: on aarch64 the real ones, on
    // x86-64 the same source through SIMDe (SSE4.1, 128 bits); null if absent.
    FastOptions neon_opt = one;
#if defined(__aarch64__)
    neon_opt.isa = "neon";
#else
    neon_opt.isa = "neon-simde";
#endif
    std::string neon_err;
    auto fast_neon = make_fast_extractor(Method::TwoShot, rig, hex, neon_opt, neon_err);
    if (!ref_na || !ref_hsv || !ref_hex || !fast1 || !fastn || !fast_ss || !fast_paper) {
        std::fprintf(stderr, "rfcam-bench: %s\n", err.c_str());
        return 1;
    }
    EdgeMap out;
    auto run = [&](Extractor& e) {
        return [&] {
            if (auto x = e.extract(f, out); !x.empty()) std::fprintf(stderr, "rfcam-bench: %s\n", x.c_str());
        };
    };
    // Warm-up sizes every buffer, then steady-state allocation is measured.
    run(*fast1)();
    run(*fastn)();
    const std::size_t bytes_before = g_allocated_bytes, count_before = g_allocations;
    for (int i = 0; i < 10; ++i) run(*fast1)(), run(*fastn)();
    const double alloc_bytes_per_frame = double(g_allocated_bytes - bytes_before) / 20.0;
    const double allocs_per_frame = double(g_allocations - count_before) / 20.0;

    const double t_ref_na = median_ms(ref_runs, run(*ref_na));
    const double t_ref_hsv = median_ms(ref_runs, run(*ref_hsv));
    const double t_ref_hex = median_ms(ref_runs, run(*ref_hex));
    // The fast extractors and Canny in interleaved rounds: this machine's
    // speed drifts within seconds, so each round times a short batch of
    // back-to-back runs of each (steady state: warm caches, as in a stream
    // of frames) and each ratio is the median of its per-round ratios.
    std::function<void()> canny;
#if defined(RFCAM_BENCH_HAVE_OPENCV)
    cv::setNumThreads(1);
    const cv::Mat rgb(h, w, CV_8UC3, in.m1.pixels.data());
    cv::Mat gray, edges;
    cv::cvtColor(rgb, gray, cv::COLOR_RGB2GRAY);
    cv::Canny(gray, edges, 50, 150, 3);
    canny = [&] { cv::Canny(gray, edges, 50, 150, 3); };
#endif
    constexpr int kBatch = 5;
    auto batch_ms = [&](const std::function<void()>& fn) { return median_ms(kBatch, fn); };
    std::vector<double> s_fast1, s_fastn, s_fast_ss, s_paper, s_canny, r_canny, r_paper_canny, r_threads;
    std::vector<double> s_neon, r_neon_canny;
    std::function<void()> fneon;
    if (fast_neon) fneon = run(*fast_neon);
    const auto f1 = run(*fast1), fn = run(*fastn), fss = run(*fast_ss), fp = run(*fast_paper);
    const int rounds = std::max(3, fast_runs / kBatch);
    for (int i = 0; i < rounds; ++i) {
        s_fast1.push_back(batch_ms(f1));
        s_fastn.push_back(batch_ms(fn));
        s_fast_ss.push_back(batch_ms(fss));
        s_paper.push_back(batch_ms(fp));
        r_threads.push_back(s_fast1.back() / s_fastn.back());
        if (fneon) s_neon.push_back(batch_ms(fneon));
        if (canny) {
            s_canny.push_back(batch_ms(canny));
            if (fneon) r_neon_canny.push_back(s_neon.back() / s_canny.back());
            r_canny.push_back(s_fast1.back() / s_canny.back());
            r_paper_canny.push_back(s_paper.back() / s_canny.back());
        }
    }
    const double t_fast1 = median(s_fast1), t_fastn = median(s_fastn), t_fast_ss = median(s_fast_ss);
    const double t_canny = median(s_canny);
    // The machine's own ceiling for thread scaling of vector-bound code.
    const bool wide = fast1->implementation() == "fast-avx512";
    const double vector_scaling = threads > 1 ? bench::vector_thread_scaling(threads, wide) : 1.0;
    // The fast path against the reference computing the same formulation.
    EdgeMap ref_out;
    if (auto x = ref_na->extract(f, ref_out); !x.empty()) std::fprintf(stderr, "rfcam-bench: %s\n", x.c_str());
    // Label pixels of `out` (after running `extract`) that differ from the reference's.
    auto differing_after = [&](const std::function<void()>& extract) {
        extract();
        int n = 0;
        for (int y = 0; y < h; ++y)
            for (int x = 0; x < w; ++x) n += out.labels.at(x, y) != ref_out.labels.at(x, y);
        return n;
    };
    const int differing = differing_after(run(*fast1));
    int edge_pixels = 0;
    for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) edge_pixels += out.labels.at(x, y) != 0;
    const int neon_differing = fneon ? differing_after(fneon) : -1;

    // One JSON object (nlohmann-json), numbers rounded to what the timing resolves.
    using json = nlohmann::ordered_json;
    auto r = [](double v, int digits) {
        const double k = std::pow(10.0, digits);
        return std::round(v * k) / k;
    };
    const json null_value = nullptr;
    json o = {{"frames", in.source}, {"width", w}, {"height", h}, {"edge_pixels", edge_pixels},
              {"label_pixels_differing_from_reference", differing},
              {"fast_implementation", fast1->implementation()}, {"threads", threads}, {"quick", quick},
              {"reference_two_shot_ms", r(t_ref_na, 3)}, {"reference_two_shot_paper_ms", r(t_ref_hsv, 3)},
              {"reference_two_shot_hexagon_ms", r(t_ref_hex, 3)}, {"fast_two_shot_1thread_ms", r(t_fast1, 3)},
              {"fast_two_shot_all_threads_ms", r(t_fastn, 3)}, {"fast_single_shot_1thread_ms", r(t_fast_ss, 3)},
              {"fast_two_shot_paper_1thread_ms", r(median(s_paper), 3)}};
    const bool have_canny = t_canny > 0;
    o["canny_1thread_ms"] = have_canny ? json(r(t_canny, 3)) : null_value;
    o["fast_vs_canny"] = have_canny ? json(r(median(r_canny), 3)) : null_value;
    o["fast_paper_vs_canny"] = have_canny ? json(r(median(r_paper_canny), 3)) : null_value;
    // neon_vs_canny: the NEON kernels on one thread / cv::Canny on one thread.
    o["neon_implementation"] = fneon ? json(fast_neon->implementation()) : null_value;
    o["neon_two_shot_1thread_ms"] = fneon ? json(r(median(s_neon), 3)) : null_value;
    o["neon_label_pixels_differing_from_reference"] = fneon ? json(neon_differing) : null_value;
    o["neon_vs_canny"] = fneon && !r_neon_canny.empty() ? json(r(median(r_neon_canny), 3)) : null_value;
    o["fast_vs_reference"] = r(t_fast1 / t_ref_na, 4);
    o["fast_vs_reference_hsv"] = r(t_fast1 / t_ref_hsv, 4);
    o["thread_scaling"] = r(median(r_threads), 3);
    o["machine_vector_thread_scaling"] = r(vector_scaling, 3);
    o["steady_state_bytes_allocated_per_frame"] = r(alloc_bytes_per_frame, 1);
    o["steady_state_allocations_per_frame"] = r(allocs_per_frame, 1);
    std::printf("%s\n", o.dump(2, ' ', false, json::error_handler_t::replace).c_str());
    return 0;
}
