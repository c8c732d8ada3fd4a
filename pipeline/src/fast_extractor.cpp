// SPDX-License-Identifier: MIT
// The fast extractor: row bands, each streamed top to bottom through small
// ring buffers (hue-saturation rows, confidence, gradients) that stay in
// cache, each followed by the hysteresis over its weak candidates; groups
// that reach another band are settled after all bands.
#include "rfcam/pipeline/fast.hpp"

#include "directions.hpp"
#include "fast_types.hpp"
#include "rfcam/pipeline/directional.hpp"
#include "rfcam/pipeline/hysteresis.hpp"

#include <pthread.h>
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>

namespace rfcam {

namespace {

using fast::Candidates;
using fast::Config;
using fast::DirSpec;
using fast::Kernels;
using fast::RowSet;

/// Spin-wait hint for the CPU.
inline void cpu_relax() {
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#elif defined(__aarch64__)
    asm volatile("yield");
#endif
}

/// Spins until done() or `budget` has passed; true if done.
template <class Done> bool spin_until(Done done, std::chrono::microseconds budget) {
    const auto until = std::chrono::steady_clock::now() + budget;
    for (;;) {
        for (int i = 0; i < 64; ++i) {
            if (done()) return true;
            cpu_relax();
        }
        if (std::chrono::steady_clock::now() >= until) return done();
    }
}

/// A fixed set of worker threads that run one job per band and wait for all.
/// Workers spin a little after a job before they sleep, so back-to-back
/// frames do not pay a thread wake-up each (a wake-up through the kernel
/// costs tens of microseconds, a sizeable part of a frame's work).
class BandPool {
public:
    explicit BandPool(int threads) {
        for (int i = 1; i < threads; ++i) workers_.emplace_back([this, i] { loop(i); });
    }
    ~BandPool() {
        {
            std::lock_guard lock(mutex_);
            stop_.store(true);
        }
        start_.notify_all();
        for (auto& t : workers_) t.join();
    }
    BandPool(const BandPool&) = delete;
    BandPool& operator=(const BandPool&) = delete;

    /// Runs job(0) on the calling thread and job(i) on worker i, returns
    /// when all are done. The job is passed by reference (no std::function,
    /// so nothing is allocated per frame).
    template <class Job> void run(Job& job) {
        if (workers_.empty()) return job(0);
        job_ctx_ = &job;
        job_call_ = [](void* ctx, int i) { (*static_cast<Job*>(ctx))(i); };
        pending_.store(static_cast<int>(workers_.size()), std::memory_order_relaxed);
        generation_.fetch_add(1, std::memory_order_release);
        {
            std::lock_guard lock(mutex_);
            if (sleepers_ > 0) start_.notify_all();
        }
        job(0);
        auto done = [this] { return pending_.load(std::memory_order_acquire) == 0; };
        if (!spin_until(done, std::chrono::microseconds(200))) {
            std::unique_lock lock(mutex_);
            main_waiting_ = true;
            done_.wait(lock, done);
            main_waiting_ = false;
        }
        job_ctx_ = nullptr;
    }

private:
    void loop(int index) {
        pthread_setname_np(pthread_self(), "rfcam-band"); // for top -H, perf and gdb
        std::uint64_t seen = 0;
        for (;;) {
            auto ready = [&] { return stop_.load() || generation_.load(std::memory_order_acquire) != seen; };
            if (!spin_until(ready, std::chrono::microseconds(50))) {
                std::unique_lock lock(mutex_);
                ++sleepers_;
                start_.wait(lock, ready);
                --sleepers_;
            }
            if (stop_.load()) return;
            seen = generation_.load(std::memory_order_acquire);
            job_call_(job_ctx_, index);
            if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
                std::lock_guard lock(mutex_);
                if (main_waiting_) done_.notify_one();
            }
        }
    }

    std::vector<std::thread> workers_;
    std::mutex mutex_;
    std::condition_variable start_, done_;
    // Published to the workers by the release increment of generation_.
    void* job_ctx_ = nullptr;
    void (*job_call_)(void*, int) = nullptr;
    std::atomic<std::uint64_t> generation_{0};
    std::atomic<int> pending_{0};
    std::atomic<bool> stop_{false};
    int sleepers_ = 0;          // guarded by mutex_
    bool main_waiting_ = false; // guarded by mutex_
};

/// Per-band working memory, sized once per frame size. A ring slot holds a
/// record of planes (hue-saturation: x1 y1 x2 y2; gradients: gx gy
/// gx^2+gy^2), `stride` floats apart: fast::record_stride() for frames up to
/// 4096 wide, so a kernel compiled for that stride addresses every plane of
/// a row from one pointer with constant offsets. Strides are 128 bytes more than a
/// multiple of 4 KiB, so the rows one kernel reads and writes together
/// (Sobel: three confidence rows in, three gradient rows out) never sit at
/// the same offset modulo 4 KiB, where the loads would wait on unrelated
/// stores.
struct BandBuffers {
    int ring_rows = 0, width = 0, stride = 0;
    std::vector<float> hs;    // ring_rows records of 4 planes
    std::vector<float> lines; // ring_rows confidence rows, then 3 records of 3 gradient planes
    std::vector<float> raw;   // Method::TwoShot: 3 records of the raw light chroma (a, b, 3 channel variances), by row mod 3, then scratch
    Candidates candidates;
    std::vector<int> group;    // hysteresis: the group being flooded
    std::vector<int> deferred; // hysteresis: a pixel of each group left for the second step
    std::vector<int> part;     // hysteresis: an 8-connected part of a group, for the chain rule

    void size(int rows, int w) {
        if (rows == ring_rows && w == width) return;
        ring_rows = rows, width = w;
        stride = fast::record_stride(w);
        if (stride == 0) stride = (w * 4 + 4095) / 4096 * 1024 + 32;
        hs.assign(static_cast<std::size_t>(4) * rows * stride, 0.0f);
        lines.assign(static_cast<std::size_t>(rows + 9) * stride, 0.0f);
        raw.assign(static_cast<std::size_t>(4 * kRawPlanes) * stride, 0.0f);
    }
    float* raw_row(int plane, int row) {
        return raw.data() + (static_cast<std::size_t>(row % 3) * kRawPlanes + plane) * stride;
    }
    /// The light kernel's scratch: a record of column sums after the 3 raw records.
    float* raw_scratch() { return raw.data() + static_cast<std::size_t>(3 * kRawPlanes) * stride; }
    static constexpr int kRawPlanes = 5;
    float* hs_row(int plane, int slot) {
        return hs.data() + (static_cast<std::size_t>(slot) * 4 + plane) * stride;
    }
    float* conf_row(int slot) { return lines.data() + static_cast<std::size_t>(slot) * stride; }
    float* grad_row(int plane, int slot) {
        return lines.data() + (static_cast<std::size_t>(ring_rows) + slot * 3 + plane) * stride;
    }
};

class FastExtractor final : public Extractor {
public:
    FastExtractor(Method m, Config cfg, const Kernels& k, const FastOptions& o, ChainTest chains)
        : method_(m), cfg_(std::move(cfg)), kernels_(k), options_(o), chains_(std::move(chains)),
          store_confidence_(o.confidence || chains_.enabled()),
          bands_(static_cast<std::size_t>(std::max(1, o.threads))),
          pool_(std::max(1, o.threads)) {
        int reach = 2; // Sobel of row y + 1 needs confidence of row y + 2
        for (const DirSpec& d : cfg_.dirs)
            for (int i = 0; i < cfg_.k; ++i) reach = std::max(reach, std::abs(d.q_dy[i]));
        k_half_ = reach;
    }

    Method method() const override { return method_; }
    std::string implementation() const override { return std::string("fast-") + kernels_.name; }

    std::string extract(const Frames& in, EdgeMap& out) override {
        const bool two = is_two_shot(method_);
        if (in.m1.empty()) return "missing M1 image";
        if (in.m1.width < 3 || in.m1.height < 3) return "M1 image is smaller than 3x3";
        if (two) {
            if (in.m2.empty()) return "missing M2 image";
            if (in.m2.width != in.m1.width || in.m2.height != in.m1.height)
                return "M2 image is " + std::to_string(in.m2.width) + "x" + std::to_string(in.m2.height) +
                       ", expected " + std::to_string(in.m1.width) + "x" + std::to_string(in.m1.height);
        }
        const int w = in.m1.width, h = in.m1.height;
        if (out.labels.width() != w || out.labels.height() != h) out.labels.resize(w, h);
        if (out.strength.width() != w || out.strength.height() != h) out.strength.resize(w, h);
        if (store_confidence_ && (out.confidence.width() != w || out.confidence.height() != h))
            out.confidence.resize(w, h);
        // With several threads, the frame is cut into more bands than threads
        // and each thread takes the next band when done with one, so a band
        // dense in edges holds the others up less. The output is the same
        // for any cut.
        const int threads = static_cast<int>(bands_.size());
        const int nb = threads == 1 ? 1 : std::min(h, threads * kBandsPerThread);
        if (slot_of_.size() != static_cast<std::size_t>(h + 2 * k_half_ + 2)) {
            slot_of_.resize(static_cast<std::size_t>(h + 2 * k_half_ + 2));
            for (std::size_t i = 0; i < slot_of_.size(); ++i)
                slot_of_[i] = static_cast<int>(i) % (2 * k_half_ + 1); // row i - K
        }
        if (bridge_width_ != w) {
            bridge_width_ = w;
            bridge_steps_.assign(static_cast<std::size_t>(256), {});
            for (int l = 1; l < 256; ++l)
                for (const ChainTest::Offset o : chains_.bridge_offsets(l)) {
                    BridgeStep b{o.dy * w + o.dx, o.dx, o.dy, {0, 0, 0}, 0};
                    for (int my = -1; my <= 1; ++my)
                        for (int mx = -1; mx <= 1; ++mx)
                            if ((mx || my) && std::abs(o.dx - mx) <= 1 && std::abs(o.dy - my) <= 1 && b.nvia < 3)
                                b.via[b.nvia++] = my * w + mx;
                    bridge_steps_[static_cast<std::size_t>(l)].push_back(b);
                }
        }
        // Every thread's buffers are sized here, whichever bands it ends up
        // taking, so a steady stream of frames allocates nothing.
        for (BandBuffers& buf : bands_) {
            buf.size(2 * k_half_ + 1, w);
            buf.candidates.reset(static_cast<std::size_t>(w) * h, w);
            // Bounded by the candidates (only touched as far as used).
            for (std::vector<int>* v : {&buf.group, &buf.deferred})
                v->reserve(static_cast<std::size_t>(w) * h);
        }
        next_band_.store(0, std::memory_order_relaxed);
        auto job = [&](int t) {
            BandBuffers& buf = bands_[static_cast<std::size_t>(t)];
            buf.deferred.clear();
            for (int b = next_band_.fetch_add(1, std::memory_order_relaxed); b < nb;
                 b = next_band_.fetch_add(1, std::memory_order_relaxed)) {
                const int y0 = h * b / nb, y1 = h * (b + 1) / nb, first = buf.candidates.count;
                run_band(in, out, buf, y0, y1);
                hysteresis_in_band(out, w, y0, y1, first, buf, nb == 1);
            }
        };
        pool_.run(job);
        hysteresis_across_bands(out, w);
        return {};
    }

private:
    /// The marks the hysteresis passes put on a candidate's label.
    static constexpr std::uint8_t kMarks = fast::kWeakBit | fast::kVisitBit;
    /// The offsets of a pixel's 8 neighbours in a plane w pixels wide.
    static std::array<int, 8> neighbours8(int w) { return {-w - 1, -w, -w + 1, -1, 1, w - 1, w, w + 1}; }

    void run_band(const Frames& in, EdgeMap& out, BandBuffers& buf, int y0, int y1) {
        const int w = in.m1.width, h = in.m1.height, K = k_half_;
        const bool two = is_two_shot(method_);
        // Each output row is cleared just before its direction pass, so its
        // lines are still in cache when candidates are written.
        auto clear_row = [&](int y) {
            std::memset(out.labels.data() + static_cast<std::size_t>(y) * w, 0, static_cast<std::size_t>(w));
            std::memset(out.strength.data() + static_cast<std::size_t>(y) * w, 0, sizeof(float) * w);
        };
        // Ring slot of row r (r >= -K): (r + K) mod R, from a table (no
        // division per call).
        const int* slots = slot_of_.data() + K;
        auto slot = [&](int r) { return slots[r]; };
        // Confidence rows are computed into the ring, where the next kernels
        // read them, and streamed out past the caches (nothing here reads
        // them again; writing them straight into the output's cold lines
        // costs more).
        auto conf_of = [&](int r) { return buf.conf_row(slot(r)); };
        // Method::TwoShot: the raw light chroma is computed one row ahead
        // (records of 3 rows, by row mod 3), and each row's estimate pools its 3x3
        // neighbourhood (rows clamped at the image's border).
        int raw_next = std::max(0, y0 - K - 1);
        auto compute_light = [&](int r) {
            for (; raw_next <= std::min(r + 1, h - 1); ++raw_next) {
                const int q = raw_next;
                kernels_.hs(cfg_, in.m1.row(q), in.m1.order == ChannelOrder::BGR, in.m2.row(q),
                            in.m2.order == ChannelOrder::BGR, w, buf.raw_row(0, q), buf.raw_row(1, q),
                            buf.raw_row(2, q), buf.raw_row(3, q), buf.raw_row(4, q));
            }
            const float* const rows[3] = {buf.raw_row(0, std::max(r - 1, 0)), buf.raw_row(0, r),
                                          buf.raw_row(0, std::min(r + 1, h - 1))};
            const int s = slot(r);
            kernels_.light(cfg_, rows, w, buf.raw_scratch(), buf.stride, buf.hs_row(0, s), buf.hs_row(1, s), buf.hs_row(2, s), buf.hs_row(3, s),
                           conf_of(r));
        };
        auto compute_hs = [&](int r) {
            const int s = slot(r);
            if (cfg_.noise_aware) compute_light(r);
            else
            kernels_.hs(cfg_, in.m1.row(r), in.m1.order == ChannelOrder::BGR, two ? in.m2.row(r) : nullptr,
                        two && in.m2.order == ChannelOrder::BGR, w, buf.hs_row(0, s), buf.hs_row(1, s), buf.hs_row(2, s), buf.hs_row(3, s), conf_of(r));
            if (store_confidence_ && r >= y0 && r < y1)
                kernels_.stream_row(out.confidence.data() + static_cast<std::size_t>(r) * w, conf_of(r), w);
        };
        auto conf_row = [&](int r) { return conf_of(std::clamp(r, 0, h - 1)); };
        auto compute_sobel = [&](int r) {
            const int g = ((r % 3) + 3) % 3;
            kernels_.sobel(conf_row(r - 1), conf_row(r), conf_row(r + 1), w, buf.grad_row(0, g), buf.grad_row(1, g),
                           buf.grad_row(2, g));
        };
        // Prologue: hue-saturation rows up to y0 + K - 1, gradients of rows y0 - 1 and y0.
        for (int r = std::max(0, y0 - K); r < std::min(h, y0 + K); ++r) compute_hs(r);
        for (int r = std::max(0, y0 - 1); r <= std::min(h - 1, y0); ++r) compute_sobel(r);
        // The direction kernel: the 8-LED one needs rows at its compiled-in stride.
        const auto directions = cfg_.ring8 && buf.stride == fast::record_stride(w) ? kernels_.ring8
                                : cfg_.axes.empty()                                ? kernels_.directions
                                                                                   : kernels_.axes;
        RowSet rs;
        rs.k_half = K;
        for (int y = y0; y < y1; ++y) {
            if (y + K < h) compute_hs(y + K);
            if (y + 1 < h) compute_sobel(y + 1);
            clear_row(y);
            if (y < 1 || y > h - 2) continue;
            for (int dy = -K; dy <= K; ++dy) {
                const int r = y + dy;
                const bool inside = r >= 0 && r < h;
                const int s = slot(r);
                rs.x1[K + dy] = inside ? buf.hs_row(0, s) : nullptr;
                rs.y1[K + dy] = inside ? buf.hs_row(1, s) : nullptr;
                rs.x2[K + dy] = inside ? buf.hs_row(2, s) : nullptr;
                rs.y2[K + dy] = inside ? buf.hs_row(3, s) : nullptr;
                rs.conf[K + dy] = inside ? conf_of(r) : nullptr;
            }
            for (int dy = -1; dy <= 1; ++dy) {
                const int g = (((y + dy) % 3) + 3) % 3;
                rs.gx[1 + dy] = buf.grad_row(0, g);
                rs.gy[1 + dy] = buf.grad_row(1, g);
                rs.mag[1 + dy] = buf.grad_row(2, g);
            }
            directions(cfg_, rs, y, w, out.labels.data() + static_cast<std::size_t>(y) * w,
                       out.strength.data() + static_cast<std::size_t>(y) * w, buf.candidates);
        }
        kernels_.stream_fence();
    }

    // Step 8 over the weak candidates only: the kernels marked them
    // (kWeakBit in the label, which the flood reads anyway) and listed them;
    // strong ones are kept as they are. Each connected group of weak
    // candidates is kept when it touches a kept pixel (a label without
    // marks). Per band, on the band's thread, then the groups that reach a
    // band's edge on one thread. Candidates are never on the image border,
    // so their 8 neighbours are all inside.

    /// The weak groups of band [y0, y1), listed in buf.candidates.index[first
    /// ..]: floods them without reading outside the band (other threads own
    /// those rows), keeps those touching a kept pixel, clears those that
    /// cannot reach another band, and defers the rest (left marked
    /// kWeakBit | kVisitBit).
    void hysteresis_in_band(EdgeMap& out, int w, int y0, int y1, int first, BandBuffers& buf, bool whole_frame) {
        using fast::kVisitBit;
        using fast::kWeakBit;
        std::uint8_t* labels = out.labels.data();
        float* strength = out.strength.data();
        const std::array<int, 8> around = neighbours8(w);
        const int lo = y0 * w, hi = y1 * w; // the band's pixel indices
        std::vector<int>& group = buf.group;
        for (int c = first; c < buf.candidates.count; ++c) {
            const int i = buf.candidates.index[static_cast<std::size_t>(c)];
            if ((labels[i] & kMarks) != kWeakBit) continue; // settled, or deferred
            group.clear();
            group.push_back(i);
            labels[i] |= kVisitBit;
            bool keep = false, edge = false;
            for (std::size_t g = 0; g < group.size(); ++g) {
                const int j = group[g];
                for (int o : around) {
                    const int k = j + o;
                    if (k < lo || k >= hi) {
                        edge = true;
                        continue;
                    }
                    const std::uint8_t v = labels[k];
                    if (v == 0) continue;
                    if (!(v & kMarks)) keep = true;
                    else if (!(v & kVisitBit)) labels[k] = v | kVisitBit, group.push_back(k);
                }
                // Across gaps along the edge; an offset past the band is
                // another band's (or, with one band, past the frame: nothing there).
                each_bridged(labels, j, lo, hi, [&](int k) {
                    const std::uint8_t v = labels[k];
                    if (k < 0) edge = edge || !whole_frame;
                    else if (!(v & kMarks)) keep = true;
                    else if (!(v & kVisitBit)) labels[k] = v | kVisitBit, group.push_back(k);
                });
            }
            if (keep) {
                for (int j : group) labels[j] &= static_cast<std::uint8_t>(~kMarks);
            } else if (!edge && (!chains_.enabled() || static_cast<int>(group.size()) < chains_.min_pixels())) {
                for (int j : group) labels[j] = 0, strength[j] = 0.0f;
            } else if (!edge && whole_frame) {
                // One band: every confidence row is written, the chain rule decides now.
                for (int j : group) labels[j] &= static_cast<std::uint8_t>(~kVisitBit);
                settle_unseeded(out, w, group, buf.part);
            } else {
                // Reaches another band, or the chain rule decides: it reads
                // confidence rows that other bands may not have written yet.
                buf.deferred.push_back(i);
            }
        }
    }

    /// Calls visit(k) for each candidate k that ChainTest::bridges() joins to
    /// candidate j across a gap (ChainRule::bridge_px), as the reference's
    /// flood does, and visit(-1) for each offset whose pixel lies outside
    /// [lo, hi) (not read: another band's rows, or past the frame). An offset
    /// is skipped where a candidate lies next to both ends: it joins them
    /// through its own 8 neighbours anyway. Candidates are at least a pixel
    /// inside the frame, so an offset past a side lands on the border (never
    /// a candidate), in this row or the next.
    template <class Visit> void each_bridged(const std::uint8_t* labels, int j, int lo, int hi, Visit&& visit) const {
        const int lj = labels[j] & ~kMarks;
        for (const BridgeStep& o : bridge_steps_[static_cast<std::size_t>(lj)]) {
            bool through = false;
            for (int t = 0; t < o.nvia && !through; ++t) {
                const int m = j + o.via[t];
                through = m >= lo && m < hi && labels[m] != 0;
            }
            if (through) continue;
            const int k = j + o.index;
            if (k < lo || k >= hi) {
                visit(-1);
                continue;
            }
            const std::uint8_t v = labels[k];
            if (v != 0 && chains_.bridges(o.dx, o.dy, lj, v & ~kMarks)) visit(k);
        }
    }

    /// A group no seed reached, its pixels marked kWeakBit only: the chain
    /// rule decides on each 8-connected part (the reference's chains are
    /// 8-connected), kept or cleared. The visit bit marks a part's pixels.
    void settle_unseeded(EdgeMap& out, int w, const std::vector<int>& group, std::vector<int>& part) {
        using fast::kVisitBit;
        using fast::kWeakBit;
        std::uint8_t* labels = out.labels.data();
        float* strength = out.strength.data();
        const std::array<int, 8> around = neighbours8(w);
        for (int s : group) {
            if ((labels[s] & kMarks) != kWeakBit) continue; // in a part already (or settled with it)
            part.clear();
            part.push_back(s);
            labels[s] |= kVisitBit;
            for (std::size_t g = 0; g < part.size(); ++g)
                for (int o : around) {
                    const int k = part[g] + o;
                    if ((labels[k] & kMarks) == kWeakBit) labels[k] |= kVisitBit, part.push_back(k);
                }
            const bool kept = chains_.keep(part, out.labels.view(), static_cast<std::uint8_t>(~kMarks), out.confidence.view());
            for (int j : part) {
                if (kept) labels[j] &= static_cast<std::uint8_t>(~kMarks);
                else labels[j] = 0, strength[j] = 0.0f;
            }
        }
    }

    /// The deferred groups, flooded across bands: kept when they touch a kept
    /// pixel or the chain rule keeps them, cleared otherwise.
    void hysteresis_across_bands(EdgeMap& out, int w) {
        using fast::kVisitBit;
        using fast::kWeakBit;
        std::uint8_t* labels = out.labels.data();
        float* strength = out.strength.data();
        const std::array<int, 8> around = neighbours8(w);
        const int npix = w * out.labels.height();
        std::vector<int>& group = bands_[0].group;
        for (const BandBuffers& b : bands_) {
            for (int i : b.deferred) {
                if ((labels[i] & kMarks) != kMarks) continue; // settled by an earlier group
                group.clear();
                group.push_back(i);
                labels[i] &= static_cast<std::uint8_t>(~kVisitBit); // in this group: weak bit only
                bool keep = false;
                for (std::size_t g = 0; g < group.size(); ++g) {
                    const int j = group[g];
                    for (int o : around) {
                        const std::uint8_t v = labels[j + o];
                        if (v == 0) continue;
                        if (!(v & kMarks)) keep = true;
                        else if ((v & kMarks) == kMarks) labels[j + o] = v & ~kVisitBit, group.push_back(j + o);
                    }
                    each_bridged(labels, j, 0, npix, [&](int k) { // k < 0: past the frame's top or bottom, nothing there
                        if (k < 0) return;
                        const std::uint8_t v = labels[k];
                        if (!(v & kMarks)) keep = true;
                        else if ((v & kMarks) == kMarks) labels[k] = v & ~kVisitBit, group.push_back(k);
                    });
                }
                if (keep || !chains_.enabled()) {
                    for (int j : group) {
                        if (keep) labels[j] &= static_cast<std::uint8_t>(~kMarks);
                        else labels[j] = 0, strength[j] = 0.0f;
                    }
                    continue;
                }
                settle_unseeded(out, w, group, bands_[0].part);
            }
        }
    }

    Method method_;
    Config cfg_;
    const Kernels& kernels_;
    FastOptions options_;
    ChainTest chains_;             // two-shot methods: weak groups kept as narrow shadows' edges
    bool store_confidence_ = true; // EdgeMap::confidence filled (asked for, or read by the chain rule)
    int k_half_ = 2;
    static constexpr int kBandsPerThread = 2;
    std::vector<BandBuffers> bands_; // one per thread
    /// ChainTest::bridge_offsets() per label (index 0 unused) as pixel index
    /// steps for the frame width `bridge_width_`.
    struct BridgeStep {
        int index, dx, dy;
        int via[3]; // the pixels next to both ends (index steps), nvia of them
        int nvia;
    };
    std::vector<std::vector<BridgeStep>> bridge_steps_;
    int bridge_width_ = -1;
    std::atomic<int> next_band_{0};
    std::vector<int> slot_of_; // ring slot of each row, from row -K
    BandPool pool_;
};

/// The reference's bilinear NMS sample offset for a step component.
void split_step(double s, int& i0, float& f) {
    const double fl = std::floor(s);
    i0 = static_cast<int>(fl);
    f = static_cast<float>(s - fl);
}

/// The ring's opposite pairs (d, d + N/2) when every direction has its exact
/// opposite there (negated normal, swapped NMS samples); empty otherwise.
std::vector<fast::AxisSpec> opposite_axes(const Config& cfg) {
    const int n = static_cast<int>(cfg.dirs.size());
    if (n % 2 != 0 || n / 2 > fast::kMaxAxes) return {};
    std::vector<fast::AxisSpec> axes;
    for (int a = 0; a < n / 2; ++a) {
        const DirSpec& p = cfg.dirs[static_cast<std::size_t>(a)];
        const DirSpec& q = cfg.dirs[static_cast<std::size_t>(a + n / 2)];
        const bool opposite = q.nx == -p.nx && q.ny == -p.ny && q.s_x0 == p.o_x0 && q.s_y0 == p.o_y0 &&
                              q.s_fx == p.o_fx && q.s_fy == p.o_fy && q.o_x0 == p.s_x0 && q.o_y0 == p.s_y0 &&
                              q.o_fx == p.s_fx && q.o_fy == p.s_fy;
        if (!opposite) return {};
        fast::AxisSpec ax;
        ax.pos = a;
        ax.neg = a + n / 2;
        ax.kind = (p.nx == 1.0f && p.ny == 0.0f) ? 1 : (p.nx == 0.0f && p.ny == 1.0f) ? 2 : 0;
        axes.push_back(ax);
    }
    return axes;
}

/// True for the product's ring: 8 directions in opposite axes whose first
/// directions step to the neighbours (1, 0), (1, 1), (0, 1), (-1, 1), with
/// normals (1, 0) and (0, 1) on the first and third, and the color check on
/// that neighbour (k = 1). ring8_row() has this geometry built in.
bool is_ring8(const Config& cfg) {
    if (cfg.dirs.size() != 8 || cfg.axes.size() != 4) return false;
    static constexpr int kStep[4][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}};
    for (int a = 0; a < 4; ++a) {
        const DirSpec& p = cfg.dirs[static_cast<std::size_t>(a)];
        const DirSpec& q = cfg.dirs[static_cast<std::size_t>(a + 4)];
        const int sx = kStep[a][0], sy = kStep[a][1];
        const bool steps = p.s_x0 == sx && p.s_y0 == sy && p.o_x0 == -sx && p.o_y0 == -sy && p.s_fx == 0.0f &&
                           p.s_fy == 0.0f && p.o_fx == 0.0f && p.o_fy == 0.0f;
        const bool checks = p.q_dx[0] == sx && p.q_dy[0] == sy && q.q_dx[0] == -sx && q.q_dy[0] == -sy;
        if (!steps || !checks || cfg.axes[static_cast<std::size_t>(a)].pos != a) return false;
    }
    return cfg.axes[0].kind == 1 && cfg.axes[2].kind == 2;
}

} // namespace

std::unique_ptr<Extractor> make_fast_extractor(Method m, const Rig& rig, const ExtractorParams& params,
                                               const FastOptions& options, std::string& error) {
    error = rig.validate();
    if (!error.empty()) return nullptr;
    if (!is_two_shot(m) && m != Method::SingleShot) {
        error = "the fast path implements two-shot, two-shot-paper and single-shot only";
        return nullptr;
    }
    if (rig.size() > fast::kMaxLeds) {
        error = "the fast path handles rigs of up to " + std::to_string(fast::kMaxLeds) + " LEDs, got " +
                std::to_string(rig.size());
        return nullptr;
    }
    const bool two = is_two_shot(m);
    const bool noise_aware = m == Method::TwoShot;
    const TwoShotParams& tp = noise_aware ? params.two_shot : params.two_shot_paper;
    const HsPlane model = two ? tp.hs_plane : params.single_shot.hs_plane;
    if (!noise_aware && model != HsPlane::Hexagon) {
        error = "the fast path needs hs_plane = \"hexagon\" (the trig-free hue-saturation plane)";
        return nullptr;
    }
    if (options.threads < 1 || options.threads > 64) {
        error = "threads must be 1..64, got " + std::to_string(options.threads);
        return nullptr;
    }
    const Kernels* k = nullptr;
    if (options.isa == "auto") {
        k = fast::neon_kernels();
        if (!k) k = fast::avx512_kernels();
        if (!k) k = fast::avx2_kernels();
        if (!k) k = &fast::scalar_kernels();
    } else if (options.isa == "avx512") {
        k = fast::avx512_kernels();
    } else if (options.isa == "avx2") {
        k = fast::avx2_kernels();
    } else if (options.isa == "neon") {
        k = fast::neon_kernels();
    } else if (options.isa == "neon-simde") {
        k = fast::neon_simde_kernels();
    } else if (options.isa == "scalar") {
        k = &fast::scalar_kernels();
    }
    if (!k) {
        error = "instruction set '" + options.isa + "' is not available here";
        return nullptr;
    }
    Config cfg;
    cfg.two_shot = two;
    cfg.thin = params.thin;
    cfg.normalize = two && !noise_aware && tp.normalize;
    cfg.noise_aware = noise_aware;
    if (noise_aware) cfg.na = NoiseAware::from(tp);
    cfg.dark_floor = std::max(1.0f, two ? tp.dark_floor : params.single_shot.dark_floor);
    cfg.k = two ? tp.k : params.single_shot.k;
    if (cfg.k < 1 || cfg.k > fast::kMaxK) {
        error = "k must be 1.." + std::to_string(fast::kMaxK);
        return nullptr;
    }
    const Hysteresis hy = two ? tp.thresholds() : params.single_shot.hysteresis;
    cfg.low = hy.low;
    cfg.low_positive = hy.low > 0.0f;
    // No direction's projection n.g can exceed |g| (up to rounding): blocks
    // whose gradient stays below low everywhere are skipped.
    cfg.gate2 = (hy.low * 0.999f) * (hy.low * 0.999f);
    cfg.cos_tol = hue_cos_tolerance(two ? tp.hue_tolerance_deg : params.single_shot.hue_tolerance_deg);
    cfg.min_saturation = params.single_shot.min_saturation;
    for (const detail::Direction& d : detail::led_directions(rig)) {
        DirSpec s;
        s.nx = static_cast<float>(d.normal.x);
        s.ny = static_cast<float>(d.normal.y);
        s.hx = d.hue_x;
        s.hy = d.hue_y;
        s.nhy = -d.hue_y;
        s.label = d.label;
        const Vec2 st = traversal_step(d.normal);
        split_step(st.x, s.s_x0, s.s_fx);
        split_step(st.y, s.s_y0, s.s_fy);
        split_step(-st.x, s.o_x0, s.o_fx);
        split_step(-st.y, s.o_y0, s.o_fy);
        for (int i = 1; i <= cfg.k; ++i) {
            int qx, qy;
            step_pixel(1 << 20, 1 << 20, 0, 0, st, i, qx, qy); // offsets only
            s.q_dx[i - 1] = qx;
            s.q_dy[i - 1] = qy;
            cfg.min_dx = std::min(cfg.min_dx, qx);
            cfg.max_dx = std::max(cfg.max_dx, qx);
        }
        cfg.dirs.push_back(s);
    }
    cfg.axes = opposite_axes(cfg);
    cfg.high = hy.high;
    cfg.ring8 = two && cfg.k == 1 && cfg.cos_tol == 0.0f && cfg.low_positive && is_ring8(cfg);
    auto hue_is = [&](int d, float ex, float ey) {
        return cfg.dirs[static_cast<std::size_t>(d)].hx == ex && cfg.dirs[static_cast<std::size_t>(d)].hy == ey;
    };
    cfg.aligned_hues = cfg.ring8 && hue_is(0, 1, 0) && hue_is(2, 0, 1) && hue_is(4, -1, 0) && hue_is(6, 0, -1);
    ChainTest chains(two ? tp.chains : ChainRule{}, detail::label_steps(detail::led_directions(rig)));
    return std::make_unique<FastExtractor>(m, std::move(cfg), *k, options, std::move(chains));
}

} // namespace rfcam
