// SPDX-License-Identifier: MIT
// `rfcam get`, `rfcam stream`, `rfcam status`, `rfcam info`: clients of rfcamd's stream protocol (docs/protocol.md).
#include "commands.hpp"
#include "edge_vis.hpp"
#include "image_io.hpp"
#include "json_text.hpp"
#include "stream_client.hpp"

#include <algorithm>
#include <chrono>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <thread>
#include <cstdio>
#include <ctime>
#include <string>
#include <vector>

namespace rfcam::cli {

namespace {

struct Connection {
    std::string host = "127.0.0.1";
    int port = proto::kDefaultPort; // what config/sim.toml serves on
    std::string token;
    double timeout_s = 10.0;
};

void add_connection(CLI::App* cmd, Connection& c) {
    cmd->add_option("--host", c.host, "rfcamd address")->capture_default_str();
    cmd->add_option("--port", c.port, "rfcamd port")->capture_default_str()->check(CLI::Range(1, 65535));
    cmd->add_option("--token", c.token, "shared token, when the server requires one");
    cmd->add_option("--timeout", c.timeout_s, "seconds to wait for the server")->capture_default_str();
}

int fail(const char* cmd, const std::string& msg, int code = kFailure) {
    std::fprintf(stderr, "rfcam %s: %s\n", cmd, msg.c_str());
    return code;
}

std::uint64_t boottime_ns() {
    timespec ts{};
    clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u + static_cast<std::uint64_t>(ts.tv_nsec);
}

std::string open(proto::StreamClient& client, const Connection& c) {
    // The daemon may still be starting: retry the connection until the timeout.
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(c.timeout_s * 1000));
    std::string err;
    for (int attempt = 0; attempt < 1000; ++attempt) {
        err = client.connect(c.host, c.port, 1000);
        if (err.empty()) break;
        if (std::chrono::steady_clock::now() >= end) return err;
        std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    if (!err.empty()) return err;
    if (!c.token.empty()) return client.hello(c.token);
    return {};
}

bool parse_encoding(const std::string& s, std::uint8_t& out) {
    if (s == "raw") out = proto::ENC_RAW;
    else if (s == "rle") out = proto::ENC_RLE;
    else if (s == "png") out = proto::ENC_PNG;
    else return false;
    return true;
}

/// `rfcam get --poses`: GET_POSES, retried while the server has no result yet
/// (not_ready) until the timeout; the JSON to `out`, or stdout when empty.
int get_poses(const Connection& c, const std::string& out) {
    proto::StreamClient client;
    if (auto e = open(client, c); !e.empty()) return fail("get", e);
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(c.timeout_s * 1000));
    std::string json;
    for (;;) {
        std::uint16_t code = 0;
        const std::string e = client.request_json(proto::GET_POSES, json, static_cast<int>(c.timeout_s * 1000), &code);
        if (e.empty()) break;
        if (code == proto::E_DISABLED) return fail("get", "the server does not run bin picking: " + e);
        if (code == proto::E_UNKNOWN_TYPE) return fail("get", "the server does not know GET_POSES (an older rfcamd): " + e);
        if (code != proto::E_NOT_READY || std::chrono::steady_clock::now() >= end) return fail("get", e);
        std::this_thread::sleep_for(std::chrono::milliseconds(250)); // the first result is seconds away
    }
    const auto doc = nlohmann::json::parse(json, nullptr, false);
    if (!doc.is_object() || !doc.contains("detections") || !doc["detections"].is_array())
        return fail("get", "bad POSES from the server: not a JSON object with a detections list", kBadInput);
    if (out.empty()) {
        std::printf("%s\n", json.c_str());
        return kOk;
    }
    {
        std::FILE* f = std::fopen(out.c_str(), "w");
        if (!f) return fail("get", out + ": cannot write: " + std::strerror(errno), kBadInput);
        const bool ok = std::fwrite(json.data(), 1, json.size(), f) == json.size() && std::fputc('\n', f) != EOF;
        if (std::fclose(f) != 0 || !ok) return fail("get", out + ": cannot write", kBadInput);
    }
    std::printf("poses of frame %llu, %zu detections, computed in %.0f ms: wrote %s\n",
                static_cast<unsigned long long>(doc.value("frame_id", 0ull)), doc["detections"].size(),
                doc.value("compute_ms", 0.0), out.c_str());
    return kOk;
}

} // namespace

void register_client(CLI::App& app, int& exit_code) {
    static Connection gc, sc, tc;
    static std::string out, vis, encoding = "rle";
    static bool poses = false;
    CLI::App* get = app.add_subcommand("get", "Save the newest edge frame from rfcamd as a PNG label map (or --poses)");
    add_connection(get, gc);
    get->add_option("--out", out, "label map PNG (0 none, k = LED k-1); with --poses the POSES JSON (default: stdout)");
    get->add_option("--vis", vis, "also a picture: edges in their LED's hue on the dimmed M1");
    get->add_option("--encoding", encoding, "label encoding on the wire: raw, rle, png")->capture_default_str();
    get->add_flag("--poses", poses,
                  "the newest bin-picking result instead (GET_POSES, JSON; waits up to --timeout for the first one)");
    get->callback([&exit_code] {
        if (poses) {
            exit_code = get_poses(gc, out);
            return;
        }
        if (out.empty()) {
            exit_code = fail("get", "--out is required (or --poses)", kBadInput);
            return;
        }
        proto::FrameOptions o;
        if (!parse_encoding(encoding, o.label_encoding)) {
            exit_code = fail("get", "--encoding must be raw, rle or png (got " + encoding + ")", kBadInput);
            return;
        }
        if (!vis.empty()) o.flags |= proto::OPT_M1, o.m1_encoding = proto::ENC_PNG;
        proto::StreamClient client;
        if (auto e = open(client, gc); !e.empty()) {
            exit_code = fail("get", e);
            return;
        }
        std::string info;
        if (!vis.empty())
            if (auto e = client.request_json(proto::GET_INFO, info); !e.empty()) {
                exit_code = fail("get", e);
                return;
            }
        std::vector<std::uint8_t> p;
        proto::put_frame_options(p, o);
        const std::uint32_t id = client.send(proto::GET_FRAME, p);
        proto::Message m;
        for (int i = 0; i < 16; ++i) {
            if (auto e = client.read(m, static_cast<int>(gc.timeout_s * 1000)); !e.empty()) {
                exit_code = fail("get", e);
                return;
            }
            if (m.header.request_id == id) break;
        }
        if (m.header.type == proto::ERROR) {
            exit_code = fail("get", proto::StreamClient::describe_error(m));
            return;
        }
        if (m.header.type != proto::EDGE_FRAME) {
            exit_code = fail("get", "unexpected reply type " + std::to_string(m.header.type) + " to GET_FRAME", kBadInput);
            return;
        }
        // A malformed frame (sizes, sections, undecodable PNG) is one line and exit 2.
        proto::DecodedFrame frame;
        if (auto e = proto::decode_edge_frame(m.payload, frame); !e.empty()) {
            exit_code = fail("get", "bad EDGE_FRAME from the server: " + e, kBadInput);
            return;
        }
        const proto::FrameMeta& meta = frame.meta;
        const Plane<std::uint8_t>& labels = frame.labels;
        ColorImage& m1 = frame.m1;
        if (auto e = save_gray_png(out, labels.view()); !e.empty()) {
            exit_code = fail("get", e, kBadInput);
            return;
        }
        if (!vis.empty()) {
            // The rig's LEDs from INFO (rig.leds[].angle_deg, hue_deg: docs/protocol.md).
            Rig rig;
            const auto doc = nlohmann::json::parse(info, nullptr, false);
            const nlohmann::json* leds = nullptr;
            if (doc.is_object() && doc.contains("rig") && doc["rig"].is_object() && doc["rig"].contains("leds"))
                leds = &doc["rig"]["leds"];
            if (!leds || !leds->is_array()) {
                exit_code = fail("get", "INFO from the server has no rig.leds list", kBadInput);
                return;
            }
            for (const auto& led : *leds) {
                if (!led.is_object() || !led.contains("angle_deg") || !led.contains("hue_deg") || !led["angle_deg"].is_number() ||
                    !led["hue_deg"].is_number()) {
                    exit_code = fail("get", "INFO from the server: an LED without numeric angle_deg and hue_deg", kBadInput);
                    return;
                }
                rig.leds.push_back({led["angle_deg"].get<double>(), led["hue_deg"].get<double>()});
            }
            if (m1.width == 0) m1 = ColorImage(labels.width(), labels.height());
            if (auto e = save_color_png(vis, render_edges(m1.view(), labels.view(), rig)); !e.empty()) {
                exit_code = fail("get", e, kBadInput);
                return;
            }
        }
        std::printf("frame %llu (M1 #%llu, M2 #%llu), %dx%d, extraction %.2f ms, dropped so far %llu: wrote %s%s%s\n",
                    static_cast<unsigned long long>(meta.frame_id), static_cast<unsigned long long>(meta.m1_sequence),
                    static_cast<unsigned long long>(meta.m2_sequence), meta.width, meta.height,
                    meta.extraction_us / 1000.0, static_cast<unsigned long long>(meta.dropped_frames), out.c_str(),
                    vis.empty() ? "" : " and ", vis.c_str());
        exit_code = kOk;
    });

    static int count = 60;
    static std::string s_encoding = "rle";
    CLI::App* stream = app.add_subcommand("stream", "Subscribe to rfcamd and report frame rate and latency (JSON)");
    add_connection(stream, sc);
    stream->add_option("-n,--frames", count, "frames to receive")->capture_default_str()->check(CLI::Range(1, 1000000));
    stream->add_option("--encoding", s_encoding, "label encoding: raw, rle, png")->capture_default_str();
    stream->callback([&exit_code] {
        proto::FrameOptions o;
        if (!parse_encoding(s_encoding, o.label_encoding)) {
            exit_code = fail("stream", "--encoding must be raw, rle or png", kBadInput);
            return;
        }
        proto::StreamClient client;
        if (auto e = open(client, sc); !e.empty()) {
            exit_code = fail("stream", e);
            return;
        }
        std::vector<std::uint8_t> p;
        proto::put_frame_options(p, o);
        client.send(proto::SUBSCRIBE, p);
        std::vector<double> latency_ms, from_exposure_ms;
        std::uint64_t first_ns = 0, last_ns = 0, skipped = 0, dropped = 0, first_id = 0, last_id = 0;
        int got = 0;
        while (got < count) {
            proto::Message m;
            if (auto e = client.read(m, static_cast<int>(sc.timeout_s * 1000)); !e.empty()) {
                exit_code = fail("stream", e);
                return;
            }
            if (m.header.type == proto::ERROR) {
                exit_code = fail("stream", proto::StreamClient::describe_error(m));
                return;
            }
            if (m.header.type != proto::EDGE_FRAME) continue;
            const std::uint64_t now = boottime_ns();
            proto::FrameMeta meta;
            std::vector<proto::Section> sections;
            if (auto e = proto::parse_edge_frame(m.payload, meta, sections); !e.empty()) {
                exit_code = fail("stream", "bad EDGE_FRAME from the server: " + e, kBadInput);
                return;
            }
            // Same host only: published_ns is the server's CLOCK_BOOTTIME.
            latency_ms.push_back(static_cast<double>(now - std::min(now, meta.published_ns)) / 1e6);
            // From the start of the newer frame's exposure (the sensor's timestamp, same clock).
            const std::uint64_t exposed = std::max(meta.m1_timestamp_ns, meta.m2_timestamp_ns);
            if (exposed > 0) from_exposure_ms.push_back(static_cast<double>(now - std::min(now, exposed)) / 1e6);
            if (!got) first_ns = now, first_id = meta.frame_id;
            last_ns = now;
            last_id = meta.frame_id;
            skipped += meta.skipped;
            dropped = meta.dropped_frames;
            ++got;
        }
        std::sort(latency_ms.begin(), latency_ms.end());
        std::sort(from_exposure_ms.begin(), from_exposure_ms.end());
        auto pct = [](const std::vector<double>& v, std::size_t num) {
            return v.empty() ? 0.0 : v[std::min(v.size() - 1, v.size() * num / 100)];
        };
        const double secs = static_cast<double>(last_ns - first_ns) / 1e9;
        const auto round_to = [](double v, int digits) {
            const double k = std::pow(10.0, digits);
            return std::round(v * k) / k;
        };
        const nlohmann::ordered_json report = {
            {"frames", got},
            {"fps", round_to(got > 1 && secs > 0 ? (got - 1) / secs : 0.0, 2)},
            {"latency_ms",
             {{"median", round_to(latency_ms[latency_ms.size() / 2], 3)},
              {"p99", round_to(latency_ms[std::min(latency_ms.size() - 1, latency_ms.size() * 99 / 100)], 3)}}},
            {"latency_from_exposure_ms",
             {{"median", round_to(pct(from_exposure_ms, 50), 3)}, {"p99", round_to(pct(from_exposure_ms, 99), 3)}}},
            {"skipped", skipped},
            {"frame_ids", {first_id, last_id}},
            {"dropped_by_daemon", dropped},
        };
        std::printf("%s\n", daemon::json_text(report).c_str());
        exit_code = kOk;
    });

    // `status` (GET_STATUS: health counters) and `info` (GET_INFO: what the
    // daemon is: size, fps, camera, extractor kernels, MCU, rig): one JSON line.
    auto json_command = [&app, &exit_code](const char* name, const char* help, std::uint16_t request) {
        CLI::App* cmd = app.add_subcommand(name, help);
        add_connection(cmd, tc);
        cmd->callback([&exit_code, name, request] {
            proto::StreamClient client;
            std::string json;
            if (auto e = open(client, tc); !e.empty()) {
                exit_code = fail(name, e);
                return;
            }
            if (auto e = client.request_json(request, json); !e.empty()) {
                exit_code = fail(name, e);
                return;
            }
            std::printf("%s\n", json.c_str());
            exit_code = kOk;
        });
    };
    json_command("status", "Print rfcamd's health counters (JSON)", proto::GET_STATUS);
    json_command("info", "Print what rfcamd is: frame size, fps, camera, extractor kernels, MCU, rig (JSON)",
                 proto::GET_INFO);
}

} // namespace rfcam::cli
