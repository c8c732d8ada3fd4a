// SPDX-License-Identifier: MIT
// Prometheus text exposition of the daemon's counters.
#include "http_metrics.hpp"

#include <cmath>
#include <cstdio>
#include <string_view>

namespace rfcam::daemon {

namespace {

std::string num(double v) {
    if (std::isinf(v)) return v > 0 ? "+Inf" : "-Inf";
    char b[40];
    std::snprintf(b, sizeof b, "%.9g", v);
    return b;
}

void family(std::string& out, const std::string& name, const char* type, const std::string& help) {
    for (const std::string_view piece : {std::string_view("# HELP "), std::string_view(name), std::string_view(" "),
                                         std::string_view(help), std::string_view("\n# TYPE "), std::string_view(name),
                                         std::string_view(" "), std::string_view(type), std::string_view("\n")})
        out.append(piece.data(), piece.size());
}

// key="value" (built by appends: GCC 12's -Wrestrict misfires on chained operator+ here).
std::string label(const char* key, std::string_view value) {
    std::string l(key);
    l += "=\"";
    l.append(value.data(), value.size());
    l += '"';
    return l;
}

void sample(std::string& out, const std::string& name, double v, const std::string& labels = {}) {
    out += name;
    if (!labels.empty()) {
        out += '{';
        out += labels;
        out += '}';
    }
    out += ' ';
    out += num(v);
    out += '\n';
}

void counter(std::string& out, const std::string& name, std::uint64_t v, const std::string& help) {
    family(out, name, "counter", help);
    sample(out, name, static_cast<double>(v));
}

void gauge(std::string& out, const std::string& name, double v, const std::string& help) {
    family(out, name, "gauge", help);
    sample(out, name, v);
}

} // namespace

Histogram::Histogram(std::vector<double> upper_bounds)
    : bounds_(std::move(upper_bounds)), buckets_(bounds_.size() + 1) {}

void Histogram::observe(double value) {
    std::size_t i = 0;
    while (i < bounds_.size() && value > bounds_[i]) ++i;
    buckets_[i].fetch_add(1, std::memory_order_relaxed);
    sum_.fetch_add(value, std::memory_order_relaxed);
    count_.fetch_add(1, std::memory_order_relaxed);
}

void Histogram::write(std::string& out, const std::string& name, const std::string& help) const {
    family(out, name, "histogram", help);
    // Read the buckets first: the count written is their sum, so the document
    // is consistent (+Inf == _count) even while observations arrive.
    std::uint64_t cumulative = 0;
    for (std::size_t i = 0; i <= bounds_.size(); ++i) {
        cumulative += buckets_[i].load(std::memory_order_relaxed);
        sample(out, name + "_bucket", static_cast<double>(cumulative),
               label("le", i < bounds_.size() ? num(bounds_[i]) : std::string("+Inf")));
    }
    sample(out, name + "_sum", sum_.load(std::memory_order_relaxed));
    sample(out, name + "_count", static_cast<double>(cumulative));
}

void HttpMetrics::count_response(int code) {
    std::size_t i = 0;
    while (i + 1 < kCountedCodes.size() && kCountedCodes[i] != code) ++i;
    responses[i].fetch_add(1, std::memory_order_relaxed);
}

std::string render_metrics(const Health& h, const HttpMetrics& m, const DaemonGauges& g) {
    std::string o;
    o.reserve(8192);
    gauge(o, "rfcam_up", g.healthy ? 1 : 0, "1 while the daemon is healthy (STATUS healthy)");
    gauge(o, "rfcam_uptime_seconds", g.uptime_s, "Time since the daemon started");
    counter(o, "rfcam_frames_captured_total", h.frames_captured, "Camera frames received");
    counter(o, "rfcam_frames_tagged_total", h.frames_tagged, "Camera frames verified against a flash report");
    family(o, "rfcam_frames_dropped_total", "counter", "Camera frames dropped, by cause");
    for (int i = 0; i < static_cast<int>(DropReason::Count); ++i)
        sample(o, "rfcam_frames_dropped_total", static_cast<double>(h.dropped[static_cast<std::size_t>(i)].load()),
               label("cause", drop_reason_name(static_cast<DropReason>(i))));
    counter(o, "rfcam_pairs_total", h.pairs, "M1/M2 pairs formed");
    counter(o, "rfcam_pairs_stale_total", h.pairs_stale, "Pairs not formed: the partner was too old");
    counter(o, "rfcam_pattern_repeats_total", h.pattern_repeats, "A pattern seen twice in a row");
    counter(o, "rfcam_pairs_skipped_busy_total", h.pairs_skipped_busy, "Pairs replaced by a newer one while extraction was busy");
    counter(o, "rfcam_frames_published_total", h.frames_published, "Edge frames published");
    counter(o, "rfcam_pairs_averaged_total", h.pairs_averaged, "Pairs that went into a mean of pipeline.average_pairs pairs");
    counter(o, "rfcam_average_restarts_total", h.average_restarts, "Means of pairs begun again because the scene moved");
    m.extraction.write(o, "rfcam_extraction_seconds", "Depth edge extraction time per edge frame");
    m.latency.write(o, "rfcam_latency_seconds", "From the start of the exposure of a pair's newer frame to the publication of its edge frame");
    counter(o, "rfcam_camera_frames_total", g.camera_frames, "Camera requests completed");
    counter(o, "rfcam_camera_frames_failed_total", g.camera_failed, "Camera requests that failed");
    counter(o, "rfcam_camera_overruns_total", g.camera_overruns, "Camera buffers overrun");
    gauge(o, "rfcam_tcp_clients_connected", static_cast<double>(h.clients_connected.load()), "TCP clients connected");
    counter(o, "rfcam_tcp_clients_total", h.clients_total, "TCP connections accepted");
    counter(o, "rfcam_tcp_clients_rejected_total", h.clients_rejected, "TCP connections refused (busy)");
    family(o, "rfcam_tcp_clients_closed_total", "counter", "TCP connections closed by the daemon, by cause");
    sample(o, "rfcam_tcp_clients_closed_total", static_cast<double>(h.clients_closed_slow.load()), label("cause", "slow"));
    sample(o, "rfcam_tcp_clients_closed_total", static_cast<double>(h.clients_closed_idle.load()), label("cause", "idle"));
    counter(o, "rfcam_tcp_request_errors_total", h.request_errors, "TCP requests answered with ERROR");
    counter(o, "rfcam_tcp_frames_sent_total", h.frames_sent, "Edge frames sent to TCP clients");
    counter(o, "rfcam_tcp_frames_skipped_total", h.frames_skipped_clients, "Subscription frames TCP clients will never get (newest wins)");
    gauge(o, "rfcam_http_connections_open", static_cast<double>(m.connections.load()), "HTTP connections open");
    counter(o, "rfcam_http_connections_total", m.connections_total, "HTTP connections accepted");
    family(o, "rfcam_http_responses_total", "counter", "HTTP responses sent by the daemon, by status code (\"other\": any other)");
    for (std::size_t i = 0; i < kCountedCodes.size(); ++i)
        sample(o, "rfcam_http_responses_total", static_cast<double>(m.responses[i].load()),
               label("code", kCountedCodes[i] ? std::to_string(kCountedCodes[i]) : std::string("other")));
    gauge(o, "rfcam_http_viewers", static_cast<double>(m.viewers.load()), "Live views open (/stream)");
    counter(o, "rfcam_http_live_frames_encoded_total", m.live_frames_encoded, "Edge frames encoded for the live view (once each)");
    counter(o, "rfcam_http_live_frames_sent_total", m.live_frames_sent, "Live view frames sent, summed over viewers");
    counter(o, "rfcam_http_live_frames_skipped_total", m.live_frames_skipped, "Live view frames a viewer never got (it was still reading an older one)");
    counter(o, "rfcam_http_snapshots_encoded_total", m.snapshots_encoded, "Snapshot pictures encoded");
    m.live_encode.write(o, "rfcam_http_live_encode_seconds", "Time to render and encode one live view frame");
    gauge(o, "rfcam_mcu_link_up", h.mcu_state.load() == 1 && g.have_leds ? 1 : 0, "1 while the MCU link is up");
    gauge(o, "rfcam_mcu_armed", g.have_leds && h.mcu_armed.load() ? 1 : 0, "1 while master mode is verified running");
    family(o, "rfcam_mcu_recoveries_total", "counter", "MCU re-arms, by cause");
    for (int i = 0; i < static_cast<int>(RecoveryCause::Count); ++i)
        sample(o, "rfcam_mcu_recoveries_total", static_cast<double>(h.mcu_recoveries[static_cast<std::size_t>(i)].load()),
               label("cause", recovery_cause_name(static_cast<RecoveryCause>(i))));
    counter(o, "rfcam_mcu_recovery_failures_total", h.mcu_recovery_failures, "MCU re-arm attempts that failed");
    counter(o, "rfcam_mcu_reports_total", h.mcu_reports, "Flash reports received from the MCU");
    counter(o, "rfcam_mcu_resets_total", h.mcu_resets, "MCU reboots seen");
    counter(o, "rfcam_mcu_events_lost_total", h.mcu_events_lost, "MCU events lost in its queue");
    counter(o, "rfcam_mcu_frames_unreported_total", g.frames_unreported, "Frames the MCU reported only as an UNREPORTED range");
    return o;
}

} // namespace rfcam::daemon
