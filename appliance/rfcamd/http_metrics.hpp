// SPDX-License-Identifier: MIT
// Prometheus text exposition (format 0.0.4) of the daemon's counters: /metrics.
#pragma once

#include "health.hpp"

#include <array>
#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

namespace rfcam::daemon {

/// A Prometheus histogram with fixed bucket bounds (seconds), lock-free:
/// observe() from any thread, write() from any other.
class Histogram {
public:
    explicit Histogram(std::vector<double> upper_bounds);
    void observe(double value);
    /// Appends `# HELP`, `# TYPE NAME histogram`, NAME_bucket{le=...} (cumulative, +Inf last), NAME_sum, NAME_count.
    void write(std::string& out, const std::string& name, const std::string& help) const;
    [[nodiscard]] std::uint64_t count() const { return count_.load(std::memory_order_relaxed); }

private:
    std::vector<double> bounds_;
    std::vector<std::atomic<std::uint64_t>> buckets_; // one per bound, then +Inf (not cumulative)
    std::atomic<std::uint64_t> count_{0};
    std::atomic<double> sum_{0.0};
};

/// HTTP status codes counted by /metrics (rfcam_http_responses_total{code}).
inline constexpr std::array<int, 10> kCountedCodes = {200, 400, 401, 404, 405, 414, 431, 500, 503, 0};

/// What the HTTP server and the frames it sees add to the daemon's Health.
struct HttpMetrics {
    Histogram extraction{{0.0005, 0.001, 0.002, 0.003, 0.005, 0.0075, 0.01, 0.015, 0.02, 0.03, 0.05, 0.1}};
    // From the start of the exposure of the pair's newer frame to publication.
    Histogram latency{{0.005, 0.01, 0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.3, 0.5, 1.0}};
    Histogram live_encode{{0.001, 0.002, 0.005, 0.01, 0.02, 0.05, 0.1}};
    std::atomic<std::uint64_t> connections{0};       // open HTTP connections
    std::atomic<std::uint64_t> connections_total{0};
    std::atomic<std::uint64_t> viewers{0};           // open live streams
    std::atomic<std::uint64_t> live_frames_encoded{0};
    std::atomic<std::uint64_t> live_frames_sent{0};
    std::atomic<std::uint64_t> live_frames_skipped{0}; // encoded frames a viewer never got (it was still reading an older one)
    std::atomic<std::uint64_t> snapshots_encoded{0};
    std::array<std::atomic<std::uint64_t>, kCountedCodes.size()> responses{}; // by kCountedCodes (0: any other)
    void count_response(int code);
};

/// Values only the daemon knows (STATUS has them too).
struct DaemonGauges {
    bool healthy = false;
    double uptime_s = 0;
    std::uint64_t frames_unreported = 0;
    bool have_leds = false;
    std::uint64_t camera_frames = 0, camera_failed = 0, camera_overruns = 0;
};

/// The whole /metrics document.
std::string render_metrics(const Health& h, const HttpMetrics& m, const DaemonGauges& g);

} // namespace rfcam::daemon
