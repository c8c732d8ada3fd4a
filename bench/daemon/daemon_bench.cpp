// SPDX-License-Identifier: MIT
// rfcamd benchmark: the daemon in-process on the virtual rig (1024x768), one loopback subscriber.
// Prints one JSON object: fps served, latency from the second frame's completion (the camera
// handing over the frame that completed the pair) to the last byte at the client, daemon RSS.
// `--quick`: ~8 s of streaming (the whole run < 20 s).
#include "daemon.hpp"
#include "stream_client.hpp"

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <vector>

using namespace rfcam;

namespace {
std::uint64_t boottime_ns() {
    timespec ts{};
    clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u + static_cast<std::uint64_t>(ts.tv_nsec);
}
long rss_kib() {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return 0;
}
} // namespace

int main(int argc, char** argv) {
    bool quick = false;
    double fps = 30.0;
    int width = 1024, height = 768;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--fps") && i + 1 < argc) fps = std::atof(argv[++i]);
        else {
            std::fprintf(stderr, "usage: rfcamd-bench [--quick] [--fps N]\n");
            return 2;
        }
    }
    const double seconds = quick ? 8.0 : 30.0;
    daemon::DaemonConfig c;
    const std::string text = "[camera]\nbackend = \"virtual-rig\"\nwidth = " + std::to_string(width) + "\nheight = " +
                             std::to_string(height) + "\nfps = " + std::to_string(fps) +
                             "\n[virtual_rig]\nscene = \"bin\"\n[pipeline]\nthreads = 2\n[health]\nlog_interval_s = 0\n"
                             "[log]\nlevel = \"warn\"\n[server]\nbind = \"127.0.0.1\"\nport = 0\n";
    if (auto e = daemon::parse_daemon_config(text, "bench.toml", ".", c); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return 1;
    }
    if (auto e = load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return 1;
    }
    daemon::Daemon d(std::move(c));
    if (d.start() < 0) {
        std::fprintf(stderr, "rfcamd-bench: %s\n", d.error().c_str());
        return 1;
    }
    proto::StreamClient client;
    if (auto e = client.connect("127.0.0.1", d.port()); !e.empty()) {
        std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
        return 1;
    }
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    client.send(proto::SUBSCRIBE, opts);
    std::vector<double> latency_ms, publish_ms;
    const std::uint64_t exposure_ns = static_cast<std::uint64_t>(d.virtual_rig()->auto_exposure_us()) * 1000u;
    std::uint64_t first = 0, last = 0;
    int frames = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000));
    const auto warm = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    for (int n = 0; n < 100000 && std::chrono::steady_clock::now() < end; ++n) {
        proto::Message m;
        if (!client.read(m, 2000).empty()) break;
        const std::uint64_t now = boottime_ns();
        if (m.header.type != proto::EDGE_FRAME || std::chrono::steady_clock::now() < warm) continue;
        proto::FrameMeta meta;
        std::vector<proto::Section> s;
        if (!proto::parse_edge_frame(m.payload, meta, s).empty()) continue;
        // The pair's second (newer) frame completed when its exposure ended: SensorTimestamp
        // (exposure start) + exposure. From there: the rig's sensor readout (the render),
        // tagging, extraction, encoding and the network. publish_ms: the network part alone.
        const std::uint64_t second = std::max(meta.m1_timestamp_ns, meta.m2_timestamp_ns) + exposure_ns;
        latency_ms.push_back(static_cast<double>(now - std::min(now, second)) / 1e6);
        publish_ms.push_back(static_cast<double>(now - std::min(now, meta.published_ns)) / 1e6);
        if (!frames) first = now;
        last = now;
        ++frames;
    }
    const long rss = rss_kib();
    const std::string status = d.status_json();
    d.stop();
    if (latency_ms.empty()) {
        std::fprintf(stderr, "rfcamd-bench: no frames\n");
        return 1;
    }
    std::sort(latency_ms.begin(), latency_ms.end());
    std::sort(publish_ms.begin(), publish_ms.end());
    const double secs = static_cast<double>(last - first) / 1e9;
    std::printf("{\"benchmark\": \"rfcamd\", \"width\": %d, \"height\": %d, \"fps_configured\": %.1f, "
                "\"fps_served\": %.2f, \"frames\": %d, "
                "\"latency_ms\": {\"from\": \"second frame's exposure end\", \"median\": %.2f, \"p99\": %.2f}, "
                "\"publish_to_client_ms\": {\"median\": %.3f, \"p99\": %.3f}, "
                "\"rss_mib\": %.1f, \"rss_note\": \"benchmark process = daemon + one client\", \"status\": %s}\n",
                width, height, fps, frames > 1 && secs > 0 ? (frames - 1) / secs : 0.0, frames,
                latency_ms[latency_ms.size() / 2], latency_ms[std::min(latency_ms.size() - 1, latency_ms.size() * 99 / 100)],
                publish_ms[publish_ms.size() / 2], publish_ms[std::min(publish_ms.size() - 1, publish_ms.size() * 99 / 100)],
                static_cast<double>(rss) / 1024.0, status.c_str());
    return 0;
}
