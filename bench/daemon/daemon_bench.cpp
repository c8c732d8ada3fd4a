// SPDX-License-Identifier: MIT
// rfcamd benchmark: the daemon in-process on the virtual rig (1024x768), one loopback subscriber.
// Prints one JSON object: fps served, latency from the second frame's completion (the camera
// handing over the frame that completed the pair) to the last byte at the client, daemon RSS.
// `--quick`: ~8 s of streaming (the whole run < 20 s).
//
// `--fairness` (issue 12, docs/performance.md): 640x480 at 15 fps, 100 RLE subscribers, 1
// subscriber with M1 as PNG, 1 client that never reads and bursts pipelined GET_FRAMEs
// (confidence + raw M1, 16 KiB at a time, reconnecting when the server closes it) and a
// PING prober. Prints the healthy subscribers' publish-to-receive p50/p99, their skipped
// frames, the RSS growth during the burst and the time stop() takes during the burst, each
// next to its target. `--fairness --quick`: 10 s of burst (the whole run < 30 s).
#include "daemon.hpp"
#include "json_text.hpp"
#include "stream_client.hpp"
#include "image_io.hpp"
#include "rfcam/rig/capture.hpp"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/epoll.h>
#include <sys/resource.h>
#include <csignal>
#include <filesystem>
#include <map>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

using namespace rfcam;

namespace {
std::uint64_t boottime_ns() {
    timespec ts{};
    clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u + static_cast<std::uint64_t>(ts.tv_nsec);
}
/// kB fields of /proc/PID/status (VmRSS, RssAnon, RssFile).
std::map<std::string, long> proc_status_kib(pid_t pid) {
    std::map<std::string, long> out;
    std::ifstream in("/proc/" + std::to_string(pid) + "/status");
    std::string line;
    while (std::getline(in, line)) {
        const auto colon = line.find(':');
        if (colon == std::string::npos || line.find(" kB") == std::string::npos) continue;
        out[line.substr(0, colon)] = std::atol(line.c_str() + colon + 1);
    }
    return out;
}

long rss_kib() { return proc_status_kib(::getpid())["VmRSS"]; }

/// The machine's steal time so far, all CPUs, in ms (/proc/stat: the time a
/// hypervisor ran something else while a vCPU of this guest wanted to run;
/// 0 on bare metal). Taken before and after a run, it tells a VM's stalls
/// from the daemon's own.
double steal_ms() {
    std::ifstream in("/proc/stat");
    std::string cpu;
    std::uint64_t v[8] = {};
    in >> cpu >> v[0] >> v[1] >> v[2] >> v[3] >> v[4] >> v[5] >> v[6] >> v[7];
    if (!in || cpu != "cpu") return 0.0;
    return static_cast<double>(v[7]) * 1000.0 / static_cast<double>(sysconf(_SC_CLK_TCK));
}
double percentile(std::vector<double> v, double p) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    const auto i = static_cast<std::size_t>(p * static_cast<double>(v.size() - 1) + 0.5);
    return v[std::min(i, v.size() - 1)];
}

/// CLOCK_REALTIME minus CLOCK_BOOTTIME, to bring the kernel's receive
/// timestamps (realtime) onto published_ns's clock.
std::int64_t realtime_minus_boottime_ns() {
    timespec r{}, b{};
    clock_gettime(CLOCK_REALTIME, &r);
    clock_gettime(CLOCK_BOOTTIME, &b);
    return (static_cast<std::int64_t>(r.tv_sec) - b.tv_sec) * 1'000'000'000 + (r.tv_nsec - b.tv_nsec);
}

/// Asks the kernel to stamp each received segment (SO_TIMESTAMPNS): drain()
/// then knows when a message reached the client's socket, not only when this
/// process's one reader thread got round to it.
void stamp_arrivals(int fd) {
    const int one = 1;
    if (fd >= 0) ::setsockopt(fd, SOL_SOCKET, SO_TIMESTAMPNS, &one, sizeof one);
}

/// Reads what `fd` has and calls on(header, payload, arrived_ns, read_ns) for
/// each complete message: arrived_ns is the kernel's receive time of the
/// segment that completed it (CLOCK_BOOTTIME; read_ns where the socket gives
/// no timestamp), read_ns when this thread read it. With one reader thread
/// for 100 sockets, read_ns includes that thread's work on the sockets before
/// this one (about 10 us each), which a client of its own would not wait for.
template <class F>
bool drain(int fd, std::vector<std::uint8_t>& buf, F&& on) {
    static const std::int64_t offset = realtime_minus_boottime_ns();
    std::uint8_t tmp[65536];
    alignas(cmsghdr) char control[CMSG_SPACE(sizeof(timespec)) + 64];
    for (;;) {
        iovec iov{tmp, sizeof tmp};
        msghdr mh{};
        mh.msg_iov = &iov;
        mh.msg_iovlen = 1;
        mh.msg_control = control;
        mh.msg_controllen = sizeof control;
        const ssize_t n = ::recvmsg(fd, &mh, MSG_DONTWAIT);
        if (n == 0) return false;
        if (n < 0) {
            if (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR) break;
            return false;
        }
        const std::uint64_t read_ns = boottime_ns();
        std::uint64_t arrived_ns = read_ns;
        for (cmsghdr* c = CMSG_FIRSTHDR(&mh); c; c = CMSG_NXTHDR(&mh, c))
            if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
                timespec ts{};
                std::memcpy(&ts, CMSG_DATA(c), sizeof ts);
                const std::int64_t t = static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec - offset;
                if (t > 0 && static_cast<std::uint64_t>(t) < read_ns) arrived_ns = static_cast<std::uint64_t>(t);
            }
        buf.insert(buf.end(), tmp, tmp + n);
        std::size_t off = 0;
        while (buf.size() - off >= proto::kHeaderBytes) {
            const proto::Header h = proto::get_header(buf.data() + off);
            if (buf.size() - off < proto::kHeaderBytes + h.payload_bytes) break;
            on(h, std::span<const std::uint8_t>(buf.data() + off + proto::kHeaderBytes, h.payload_bytes), arrived_ns, read_ns);
            off += proto::kHeaderBytes + h.payload_bytes;
        }
        buf.erase(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(off));
        if (static_cast<std::size_t>(n) < sizeof tmp) break;
    }
    return true;
}

int raw_connect(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) {
        ::close(fd);
        return -1;
    }
    return fd;
}

/// A temporary directory, removed with everything in it when the object goes away.
struct TempDir {
    std::filesystem::path path;
    ~TempDir() {
        std::error_code ec;
        if (!path.empty()) std::filesystem::remove_all(path, ec);
    }
};
/// A replay folder in a new temporary directory: a `bin` pair rendered at
/// width x height (m1.png, m2.png) and a manifest at `fps`. Empty on success.
std::string write_replay_folder(TempDir& dir, int width, int height, double fps) {
    char tmpl[] = "/tmp/rfcamd-bench-replay-XXXXXX";
    if (!mkdtemp(tmpl)) return std::string("mkdtemp: ") + std::strerror(errno);
    dir.path = tmpl;
    sim::SimConfig cfg = sim::default_config("bin", 1);
    cfg.scene.width = width;
    cfg.scene.height = height;
    cfg.scene.size_given = true;
    sim::CaptureSet cap;
    sim::CaptureOptions only_pair;
    only_pair.flashes = only_pair.white = only_pair.ambient = false;
    if (auto e = sim::render_capture_set(cfg, cap, only_pair); !e.empty()) return e;
    if (auto e = save_color_png((dir.path / "m1.png").string(), cap.m1); !e.empty()) return e;
    if (auto e = save_color_png((dir.path / "m2.png").string(), cap.m2); !e.empty()) return e;
    std::ofstream m(dir.path / "manifest.toml");
    m << "fps = " << fps << "\nloop = true\n[[frame]]\nfile = \"m1.png\"\nslot = 0\n[[frame]]\nfile = \"m2.png\"\nslot = 1\n";
    m.close();
    return m ? std::string() : "cannot write the manifest";
}

int fairness(bool quick, int kRle, bool with_png, bool with_burst, bool replay) {
    constexpr int kWidth = 640, kHeight = 480;
    constexpr double kFps = 15.0;
    const double burst_seconds = quick ? 10.0 : 60.0;
    daemon::DaemonConfig c;
    // --replay: the camera is a replayed pair (as a real sensor, it costs the host no
    // CPU); by default the virtual rig renders every frame (~70% of a core here).
    TempDir replay_dir;
    if (replay)
        if (auto e = write_replay_folder(replay_dir, kWidth, kHeight, kFps); !e.empty()) {
            std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
            return 1;
        }
    const std::string text =
        "[camera]\nbackend = \"" + std::string(replay ? "replay" : "virtual-rig") + "\"\nwidth = " + std::to_string(kWidth) +
        "\nheight = " + std::to_string(kHeight) + "\nfps = " + std::to_string(kFps) +
        (replay ? "\nreplay_dir = \"" + replay_dir.path.string() + "\"\n[led]\nlink = \"replay\"\n" : std::string("\n[virtual_rig]\nscene = \"bin\"\n")) +
        "[pipeline]\nthreads = 2\n[health]\nlog_interval_s = 0\n"
        "[log]\nlevel = \"error\"\n[server]\nbind = \"127.0.0.1\"\nport = 0\nmax_clients = 128\n";
    if (auto e = daemon::parse_daemon_config(text, "bench.toml", ".", c); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return 1;
    }
    if (auto e = load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig); !e.empty()) {
        std::fprintf(stderr, "%s\n", e.c_str());
        return 1;
    }
    const long rss_before_start = rss_kib();
    daemon::Daemon d(std::move(c));
    if (d.start() < 0) {
        std::fprintf(stderr, "rfcamd-bench: %s\n", d.error().c_str());
        return 1;
    }
    const int port = d.port();
    // Subscribers: 0..kRle-1 RLE labels, kRle: RLE labels + M1 as PNG.
    std::vector<std::unique_ptr<proto::StreamClient>> subs;
    for (int i = 0; i <= kRle; ++i) {
        subs.push_back(std::make_unique<proto::StreamClient>());
        if (i == kRle && !with_png) break; // connected, never subscribed
        if (auto e = subs.back()->connect("127.0.0.1", port); !e.empty()) {
            std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
            return 1;
        }
        std::vector<std::uint8_t> opts;
        proto::put_frame_options(opts, i < kRle ? proto::FrameOptions{proto::ENC_RLE, 0, proto::ENC_RAW}
                                                : proto::FrameOptions{proto::ENC_RLE, proto::OPT_M1, proto::ENC_PNG});
        subs.back()->send(proto::SUBSCRIBE, opts);
    }
    proto::StreamClient pinger;
    if (auto e = pinger.connect("127.0.0.1", port); !e.empty()) {
        std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
        return 1;
    }

    std::atomic<bool> measuring{false}, bursting{false}, done{false};
    std::atomic<std::uint64_t> stop_ns{0};
    // Receiver: one poll() thread over every subscriber and the pinger.
    struct Stats {
        std::vector<double> healthy_ms, healthy_read_ms, png_ms, ping_ms;
        std::uint64_t healthy_bytes = 0;
        std::uint64_t healthy_skipped = 0, healthy_gaps = 0, png_skipped = 0, png_frames = 0, after_stop = 0;
        std::vector<int> frames;
        std::vector<std::uint64_t> last_id;
    } st;
    st.frames.assign(kRle + 1, 0);
    st.last_id.assign(kRle + 1, 0);
    std::thread receiver([&] {
        pthread_setname_np(pthread_self(), "bench-recv");
        std::vector<std::vector<std::uint8_t>> bufs(kRle + 2);
        std::vector<bool> open(kRle + 2, true);
        // epoll: a wakeup costs O(ready sockets), so the receiver keeps up with the fan-out.
        const int ep = epoll_create1(EPOLL_CLOEXEC);
        std::vector<int> fd_of(kRle + 2, -1);
        for (int i = 0; i <= kRle + 1; ++i) {
            const int fd = i <= kRle ? subs[static_cast<std::size_t>(i)]->fd() : pinger.fd();
            fd_of[static_cast<std::size_t>(i)] = fd;
            stamp_arrivals(fd);
            if (fd < 0) continue;
            epoll_event ev{};
            ev.events = EPOLLIN;
            ev.data.u32 = static_cast<std::uint32_t>(i);
            epoll_ctl(ep, EPOLL_CTL_ADD, fd, &ev);
        }
        epoll_event events[128];
        std::uint64_t next_ping = 0, ping_sent = 0;
        std::uint32_t ping_id = 0;
        while (!done) {
            const int nev = epoll_wait(ep, events, 128, 20);
            const std::uint64_t t = boottime_ns();
            if (open[kRle + 1] && !ping_sent && t >= next_ping) {
                ping_id = pinger.send(proto::PING, {1, 2, 3, 4});
                ping_sent = t;
            }
            for (int e = 0; e < nev; ++e) {
                const std::size_t i = events[e].data.u32;
                if (!open[i]) continue;
                const bool ok = drain(fd_of[i], bufs[i], [&](const proto::Header& h, std::span<const std::uint8_t> p, std::uint64_t now, std::uint64_t read_ns) {
                    if (i == static_cast<std::size_t>(kRle + 1)) {
                        if (h.type == proto::PONG && h.request_id == ping_id && ping_sent) {
                            if (measuring) st.ping_ms.push_back(static_cast<double>(now - ping_sent) / 1e6);
                            ping_sent = 0;
                            next_ping = now + 100'000'000u;
                        }
                        return;
                    }
                    if (h.type != proto::EDGE_FRAME) return;
                    proto::FrameMeta meta;
                    std::vector<proto::Section> s;
                    if (!proto::parse_edge_frame(p, meta, s).empty()) return;
                    if (stop_ns && meta.published_ns >= stop_ns) ++st.after_stop;
                    const double ms = static_cast<double>(now - std::min(now, meta.published_ns)) / 1e6;
                    if (measuring) {
                        ++st.frames[i];
                        if (i < static_cast<std::size_t>(kRle)) {
                            st.healthy_ms.push_back(ms);
                            st.healthy_read_ms.push_back(static_cast<double>(read_ns - std::min(read_ns, meta.published_ns)) / 1e6);
                            st.healthy_bytes += proto::kHeaderBytes + p.size();
                            st.healthy_skipped += meta.skipped;
                            if (st.last_id[i] && meta.frame_id > st.last_id[i] + 1) st.healthy_gaps += meta.frame_id - st.last_id[i] - 1;
                        } else {
                            st.png_ms.push_back(ms);
                            st.png_skipped += meta.skipped;
                            ++st.png_frames;
                        }
                    }
                    st.last_id[i] = meta.frame_id;
                });
                if (!ok) {
                    open[i] = false;
                    epoll_ctl(ep, EPOLL_CTL_DEL, fd_of[i], nullptr);
                }
            }
        }
        ::close(ep);
    });
    // The bad client: never reads, sends pipelined GET_FRAMEs (confidence + raw M1), 16 KiB at a
    // time, as fast as the socket takes them; reconnects when the server closes it.
    std::atomic<std::uint64_t> burst_bytes{0}, burst_connections{0};
    std::atomic<long> rss_peak{0};
    std::thread burster([&] {
        std::vector<std::uint8_t> burst;
        std::vector<std::uint8_t> opts;
        proto::put_frame_options(opts, {proto::ENC_RAW, proto::OPT_CONFIDENCE | proto::OPT_M1, proto::ENC_RAW});
        for (std::uint32_t id = 1; burst.size() < 16384; ++id) {
            proto::Header h;
            h.type = proto::GET_FRAME;
            h.request_id = id;
            h.payload_bytes = 4;
            proto::put_header(burst, h);
            burst.insert(burst.end(), opts.begin(), opts.end());
        }
        int fd = -1;
        std::size_t off = 0;
        while (!done) {
            if (!bursting || !with_burst) {
                std::this_thread::sleep_for(std::chrono::milliseconds(5));
                continue;
            }
            if (fd < 0) {
                fd = raw_connect(port);
                if (fd < 0) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(20));
                    continue;
                }
                ++burst_connections;
            }
            const ssize_t n = ::send(fd, burst.data() + off, burst.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
            if (n > 0) {
                burst_bytes += static_cast<std::uint64_t>(n);
                off = (off + static_cast<std::size_t>(n)) % burst.size();
            } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
                std::this_thread::sleep_for(std::chrono::milliseconds(2));
            } else {
                ::close(fd); // closed by the server (ERROR timeout): again
                fd = -1;
                off = 0;
            }
        }
        if (fd >= 0) ::close(fd);
    });

    // Warm up (subscriptions in place, first frames, encodings made once), then the burst.
    std::this_thread::sleep_for(std::chrono::seconds(2));
    const long rss0 = rss_kib();
    const double steal0 = steal_ms();
    const std::uint64_t published0 = d.health().frames_published;
    const std::uint64_t skipped0 = d.health().frames_skipped_clients;
    measuring = true;
    bursting = true;
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(burst_seconds * 1000));
    bool aborted = false;
    while (std::chrono::steady_clock::now() < end) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        const long r = rss_kib();
        rss_peak = std::max(rss_peak.load(), r);
        if (r - rss0 > 1024 * 1024) { // safety: more than 1 GiB of growth, end the run
            aborted = true;
            break;
        }
    }
    measuring = false;
    const double stolen = steal_ms() - steal0;
    const std::uint64_t published = d.health().frames_published - published0;
    const std::string status = d.status_json();
    const std::uint64_t status_skipped = d.health().frames_skipped_clients - skipped0;
    // stop() while the burst runs (what SIGTERM does in rfcamd).
    stop_ns = boottime_ns();
    const auto t0 = std::chrono::steady_clock::now();
    d.stop();
    const double stop_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    done = true;
    receiver.join();
    burster.join();
    int min_frames = 1 << 30;
    for (int i = 0; i < kRle; ++i) min_frames = std::min(min_frames, st.frames[static_cast<std::size_t>(i)]);
    const double p50 = percentile(st.healthy_ms, 0.5), p99 = percentile(st.healthy_ms, 0.99);
    const double growth = static_cast<double>(rss_peak - rss0) / 1024.0;
    const bool ok_p99 = !st.healthy_ms.empty() && p99 <= 2.0, ok_skip = st.healthy_skipped == 0 && st.healthy_gaps == 0,
               ok_rss = growth <= 16.0, ok_stop = stop_s <= 2.0;
    using json = nlohmann::ordered_json;
    const auto r = [](double v, int digits) {
        const double k = std::pow(10.0, digits);
        return std::round(v * k) / k;
    };
    const json report = {
        {"benchmark", "rfcamd-fairness"},
        {"camera", replay ? "replay" : "virtual-rig"},
        {"width", kWidth},
        {"height", kHeight},
        {"fps_configured", kFps},
        {"rle_subscribers", kRle},
        {"png_m1_subscribers", with_png ? 1 : 0},
        {"bursting_clients", with_burst ? 1 : 0},
        {"burst_seconds", burst_seconds},
        {"aborted_rss_over_1gib", aborted},
        {"frames_published", published},
        {"min_frames_per_healthy_subscriber", min_frames == (1 << 30) ? 0 : min_frames},
        {"burst", {{"bytes_sent", burst_bytes.load()}, {"connections", burst_connections.load()}}},
        {"healthy_frame_bytes_mean",
         r(st.healthy_ms.empty() ? 0.0 : static_cast<double>(st.healthy_bytes) / static_cast<double>(st.healthy_ms.size()), 0)},
        {"healthy_publish_to_receive_ms",
         {{"p50", r(p50, 3)}, {"p99", r(p99, 3)}, {"max", r(percentile(st.healthy_ms, 1.0), 3)},
          {"samples", st.healthy_ms.size()}, {"target_p99", 2.0}, {"ok", ok_p99},
          {"clock", "kernel receive timestamp of the client socket (SO_TIMESTAMPNS)"}}},
        {"healthy_publish_to_read_ms",
         {{"p50", r(percentile(st.healthy_read_ms, 0.5), 3)}, {"p99", r(percentile(st.healthy_read_ms, 0.99), 3)},
          {"note", "when the benchmark's one reader thread read it, after its work on the sockets before"}}},
        {"healthy_skipped",
         {{"sum_of_skipped_fields", st.healthy_skipped}, {"frame_id_gaps", st.healthy_gaps}, {"target", 0}, {"ok", ok_skip}}},
        {"png_m1_subscriber",
         {{"frames", st.png_frames}, {"skipped", st.png_skipped}, {"publish_to_receive_p50_ms", r(percentile(st.png_ms, 0.5), 3)},
          {"p99_ms", r(percentile(st.png_ms, 0.99), 3)}}},
        {"status_frames_skipped_during_burst", status_skipped},
        {"ping_rtt_ms",
         {{"p50", r(percentile(st.ping_ms, 0.5), 3)}, {"p99", r(percentile(st.ping_ms, 0.99), 3)},
          {"max", r(percentile(st.ping_ms, 1.0), 3)}, {"samples", st.ping_ms.size()}}},
        {"rss_growth_mib",
         {{"value", r(growth, 1)}, {"target", 16.0}, {"ok", ok_rss}, {"at_burst_start_mib", r(static_cast<double>(rss0) / 1024.0, 1)},
          {"before_daemon_start_mib", r(static_cast<double>(rss_before_start) / 1024.0, 1)}}},
        {"stop_during_burst_s", {{"value", r(stop_s, 3)}, {"target", 2.0}, {"ok", ok_stop}}},
        {"steal_ms_during_burst", r(stolen, 0)}, // the VM's, all vCPUs: 0 on bare metal
        {"all_ok", ok_p99 && ok_skip && ok_rss && ok_stop},
        {"status", json::parse(status, nullptr, false)},
    };
    std::printf("%s\n", daemon::json_text(report).c_str());
    return 0;
}

// `--browsers N` (issue 16, docs/http.md): 640x480 at 15 fps, `--subscribers` RLE subscribers
// (default 50) throughout; N live views (HTTP /stream, read as fast as they come, plus /status
// once a second, as the page does) on and off in alternating phases. Prints the subscribers'
// publish-to-receive p50/p99 with and without the browsers and the difference, next to its
// target (p99 within 1 ms).
int browsers(bool quick, int n_subs, int n_browsers) {
    const double phase_s = quick ? 4.0 : 10.0;
    constexpr int kPhases = 4; // off, on, off, on
    daemon::DaemonConfig c;
    const std::string text = "[camera]\nbackend = \"virtual-rig\"\nwidth = 640\nheight = 480\nfps = 15.0\n"
                             "[virtual_rig]\nscene = \"bin\"\n[pipeline]\nthreads = 2\n[health]\nlog_interval_s = 0\n"
                             "[log]\nlevel = \"error\"\n[server]\nbind = \"127.0.0.1\"\nport = 0\nmax_clients = 128\n"
                             "[http]\nport = 0\nmax_connections = 64\n";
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
    const int port = d.port(), http_port = d.http_port();
    std::vector<std::unique_ptr<proto::StreamClient>> subs;
    for (int i = 0; i < n_subs; ++i) {
        subs.push_back(std::make_unique<proto::StreamClient>());
        if (auto e = subs.back()->connect("127.0.0.1", port); !e.empty()) {
            std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
            return 1;
        }
        std::vector<std::uint8_t> opts;
        proto::put_frame_options(opts, proto::FrameOptions{proto::ENC_RLE, 0, proto::ENC_RAW});
        subs.back()->send(proto::SUBSCRIBE, opts);
    }
    std::atomic<int> phase{-1}; // measured phase: -1 none (warm-up, settling), 0..kPhases-1
    std::atomic<bool> browsers_on{false}, done{false};
    std::vector<double> ms[2]; // [0] without browsers, [1] with
    std::thread receiver([&] {
        std::vector<std::vector<std::uint8_t>> bufs(static_cast<std::size_t>(n_subs));
        const int ep = epoll_create1(EPOLL_CLOEXEC);
        for (int i = 0; i < n_subs; ++i) {
            epoll_event ev{};
            ev.events = EPOLLIN;
            ev.data.u32 = static_cast<std::uint32_t>(i);
            epoll_ctl(ep, EPOLL_CTL_ADD, subs[static_cast<std::size_t>(i)]->fd(), &ev);
            stamp_arrivals(subs[static_cast<std::size_t>(i)]->fd());
        }
        epoll_event events[128];
        while (!done) {
            const int nev = epoll_wait(ep, events, 128, 20);
            for (int e = 0; e < nev; ++e) {
                const std::size_t i = events[e].data.u32;
                const bool ok = drain(subs[i]->fd(), bufs[i], [&](const proto::Header& h, std::span<const std::uint8_t> p, std::uint64_t now, std::uint64_t) {
                    if (h.type != proto::EDGE_FRAME) return;
                    proto::FrameMeta meta;
                    std::vector<proto::Section> sec;
                    if (!proto::parse_edge_frame(p, meta, sec).empty()) return;
                    const int ph = phase;
                    if (ph >= 0)
                        ms[ph % 2].push_back(static_cast<double>(now - std::min(now, meta.published_ns)) / 1e6);
                });
                if (!ok) epoll_ctl(ep, EPOLL_CTL_DEL, subs[i]->fd(), nullptr);
            }
        }
        ::close(ep);
    });
    // The browsers: each reads /stream while its phase is on, and asks /status once a second.
    std::atomic<std::uint64_t> stream_bytes{0}, status_ok{0};
    std::vector<std::thread> views;
    for (int b = 0; b < n_browsers; ++b)
        views.emplace_back([&] {
            // They stand for browsers on other machines: their own reading is not the
            // daemon's cost, so it must not take the CPU from the subscribers' receiver.
            [[maybe_unused]] const int r = setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), 19);
            char buf[65536];
            while (!done) {
                if (!browsers_on) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(5));
                    continue;
                }
                const int fd = raw_connect(http_port);
                if (fd < 0) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(20));
                    continue;
                }
                const std::string req = "GET /stream HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n";
                [[maybe_unused]] auto w = ::send(fd, req.data(), req.size(), MSG_NOSIGNAL);
                std::uint64_t next_status = boottime_ns() + 1'000'000'000u;
                while (!done && browsers_on) {
                    pollfd pf{fd, POLLIN, 0};
                    if (::poll(&pf, 1, 20) > 0) {
                        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
                        if (n <= 0) break;
                        stream_bytes += static_cast<std::uint64_t>(n);
                    }
                    if (boottime_ns() >= next_status) {
                        next_status += 1'000'000'000u;
                        const int sfd = raw_connect(http_port);
                        const std::string sreq = "GET /status HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
                        if (sfd >= 0 && ::send(sfd, sreq.data(), sreq.size(), MSG_NOSIGNAL) > 0) {
                            timeval tv{2, 0};
                            setsockopt(sfd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
                            const ssize_t n = ::recv(sfd, buf, sizeof buf, 0);
                            if (n > 12 && std::strncmp(buf, "HTTP/1.1 200", 12) == 0) ++status_ok;
                        }
                        if (sfd >= 0) ::close(sfd);
                    }
                }
                ::close(fd);
            }
        });
    std::this_thread::sleep_for(std::chrono::seconds(2));
    std::uint64_t encoded_on = 0;
    double stolen[2] = {0.0, 0.0}; // the VM's steal time in the phases without and with browsers
    for (int ph = 0; ph < kPhases; ++ph) {
        // A second of settling (browsers connecting or gone), unmeasured, then the phase.
        phase = -1;
        browsers_on = ph % 2 == 1;
        std::this_thread::sleep_for(std::chrono::seconds(1));
        phase = ph;
        const double steal0 = steal_ms();
        std::this_thread::sleep_for(std::chrono::milliseconds(static_cast<int>(phase_s * 1000)));
        stolen[ph % 2] += steal_ms() - steal0;
    }
    phase = -1;
    browsers_on = false;
    const std::string status = d.status_json();
    encoded_on = static_cast<std::uint64_t>(proto::json_number(status, "frames_published", 0));
    done = true;
    for (auto& v : views) v.join();
    receiver.join();
    d.stop();
    const double p50_off = percentile(ms[0], 0.5), p99_off = percentile(ms[0], 0.99);
    const double p50_on = percentile(ms[1], 0.5), p99_on = percentile(ms[1], 0.99);
    const double diff = p99_on - p99_off;
    const bool ok = !ms[0].empty() && !ms[1].empty() && diff <= 1.0 && stream_bytes > 0;
    const auto r3 = [](double v) { return std::round(v * 1000.0) / 1000.0; };
    const nlohmann::ordered_json report = {
        {"benchmark", "rfcamd-browsers"},
        {"width", 640},
        {"height", 480},
        {"fps_configured", 15.0},
        {"rle_subscribers", n_subs},
        {"browsers", n_browsers},
        {"phase_seconds", phase_s},
        {"phases", kPhases},
        {"without_browsers_ms", {{"p50", r3(p50_off)}, {"p99", r3(p99_off)}, {"samples", ms[0].size()}}},
        {"with_browsers_ms", {{"p50", r3(p50_on)}, {"p99", r3(p99_on)}, {"samples", ms[1].size()}}},
        {"p99_difference_ms", r3(diff)},
        {"steal_ms", {{"without_browsers", std::round(stolen[0])}, {"with_browsers", std::round(stolen[1])}}}, // the VM's; 0 on bare metal
        {"target_difference_ms", 1.0},
        {"browser_stream_mib", std::round(static_cast<double>(stream_bytes) / 1048576.0 * 10.0) / 10.0},
        {"browser_status_replies", status_ok.load()},
        {"frames_published", encoded_on},
        {"ok", ok},
    };
    std::printf("%s\n", daemon::json_text(report).c_str());
    return ok ? 0 : 1;
}
/// Distinct shared objects mapped by PID.
int mapped_libraries(pid_t pid) {
    std::ifstream in("/proc/" + std::to_string(pid) + "/maps");
    std::string line;
    std::vector<std::string> libs;
    while (std::getline(in, line)) {
        const auto slash = line.find('/');
        if (slash == std::string::npos) continue;
        const std::string path = line.substr(slash);
        if (path.find(".so") != std::string::npos && std::find(libs.begin(), libs.end(), path) == libs.end())
            libs.push_back(path);
    }
    return static_cast<int>(libs.size());
}

/// The rfcamd binary itself with the replay backend: a 1024x768 bin pair
/// (rendered here, written as PNGs with a manifest), 30 fps, 4 threads, one
/// RLE subscriber; its RSS from /proc after the run, split into anonymous
/// and file-backed pages. Target: 64 MiB (docs/performance.md).
int replay_memory(bool quick) {
    TempDir replay_dir;
    if (auto e = write_replay_folder(replay_dir, 1024, 768, 30.0); !e.empty()) {
        std::fprintf(stderr, "rfcamd-bench: %s\n", e.c_str());
        return 1;
    }
    const std::filesystem::path& dir = replay_dir.path;
    // A free port for the child: bound here to port 0, then released.
    int port = 0;
    {
        const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        socklen_t len = sizeof a;
        if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
            ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
            std::fprintf(stderr, "rfcamd-bench: no free port: %s\n", std::strerror(errno));
            return 1;
        }
        port = ntohs(a.sin_port);
        ::close(fd);
    }
    {
        std::ofstream c(dir / "rfcamd.toml");
        c << "[camera]\nbackend = \"replay\"\nreplay_dir = \".\"\nwidth = 1024\nheight = 768\nfps = 30\n"
          << "[rig]\nfile = \"" << RFCAM_SOURCE_DIR << "/config/rig-8.toml\"\n[led]\nlink = \"replay\"\n"
          << "[pipeline]\nthreads = 4\n[server]\nbind = \"127.0.0.1\"\nport = " << port
          << "\n[http]\nenabled = false\n[health]\nlog_interval_s = 0\n[log]\nlevel = \"warn\"\n";
    }
    const std::string config = (dir / "rfcamd.toml").string();
    const pid_t pid = ::fork();
    if (pid < 0) {
        std::fprintf(stderr, "rfcamd-bench: fork: %s\n", std::strerror(errno));
        return 1;
    }
    if (pid == 0) {
        ::execl(RFCAMD_PATH, RFCAMD_PATH, "--config", config.c_str(), static_cast<char*>(nullptr));
        std::fprintf(stderr, "rfcamd-bench: cannot run %s: %s\n", RFCAMD_PATH, std::strerror(errno));
        ::_exit(127);
    }
    auto finish = [&](int rc) {
        ::kill(pid, SIGTERM);
        int st = 0;
        ::waitpid(pid, &st, 0);
        return rc;
    };
    proto::StreamClient client;
    std::string err = "not started";
    for (int i = 0; i < 100 && !err.empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        err = client.connect("127.0.0.1", static_cast<std::uint16_t>(port));
    }
    if (!err.empty()) {
        std::fprintf(stderr, "rfcamd-bench: rfcamd (replay) did not come up: %s\n", err.c_str());
        return finish(1);
    }
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    client.send(proto::SUBSCRIBE, opts);
    const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(quick ? 4 : 15);
    int frames = 0;
    long peak = 0;
    std::map<std::string, long> st;
    while (std::chrono::steady_clock::now() < end) {
        proto::Message m;
        if (!client.read(m, 2000).empty()) break;
        if (m.header.type != proto::EDGE_FRAME) continue;
        ++frames;
        if (frames % 10 == 0) {
            auto now = proc_status_kib(pid);
            if (now["VmRSS"] > peak) peak = now["VmRSS"];
            st = std::move(now);
        }
    }
    const int libs = mapped_libraries(pid);
    st = proc_status_kib(pid);
    peak = std::max(peak, st["VmRSS"]);
    const int rc = finish(0);
    const auto mib = [](long kib) { return std::round(static_cast<double>(kib) / 1024.0 * 10.0) / 10.0; };
    const double rss = mib(st["VmRSS"]);
    const bool ok = frames >= (quick ? 30 : 150) && mib(peak) <= 64.0;
    const nlohmann::ordered_json report = {
        {"benchmark", "rfcamd-replay-memory"},
        {"width", 1024},
        {"height", 768},
        {"fps_configured", 30.0},
        {"threads", 4},
        {"frames_received", frames},
        {"rss_mib", rss},
        {"rss_peak_mib", mib(peak)},
        {"anonymous_mib", mib(st["RssAnon"])},
        {"file_backed_mib", mib(st["RssFile"])},
        {"shared_libraries", libs},
        {"target_mib", 64.0},
        {"rss_vs_target", std::round(mib(peak) / 64.0 * 1000.0) / 1000.0},
        {"ok", ok},
    };
    std::printf("%s\n", daemon::json_text(report).c_str());
    return rc == 0 && ok ? 0 : 1;
}

} // namespace

int main(int argc, char** argv) {
    bool quick = false, fair = false, png = true, burst = true, replay = false, replay_cam = false;
    int rle = 100, n_browsers = 0;
    bool rle_given = false;
    double fps = 30.0;
    int width = 1024, height = 768;
    for (int i = 1; i < argc; ++i) {
        if (!std::strcmp(argv[i], "--quick")) quick = true;
        else if (!std::strcmp(argv[i], "--fairness")) fair = true;
        else if (!std::strcmp(argv[i], "--no-png")) png = false; // --fairness without the PNG subscriber
        else if (!std::strcmp(argv[i], "--no-burst")) burst = false; // --fairness without the bursting client
        else if (!std::strcmp(argv[i], "--subscribers") && i + 1 < argc) rle = std::max(1, std::atoi(argv[++i])), rle_given = true;
        else if (!std::strcmp(argv[i], "--browsers") && i + 1 < argc) n_browsers = std::max(1, std::atoi(argv[++i]));
        else if (!std::strcmp(argv[i], "--fps") && i + 1 < argc) fps = std::atof(argv[++i]);
        else if (!std::strcmp(argv[i], "--replay-memory")) replay = true;
        else if (!std::strcmp(argv[i], "--replay")) replay_cam = true; // --fairness with a replayed camera
        else {
            std::fprintf(stderr, "usage: rfcamd-bench [--quick] [--fps N] [--fairness [--replay] [--subscribers N] [--no-png] [--no-burst]]\n"
                                 "       rfcamd-bench [--quick] --browsers N [--subscribers N]\n"
                                 "       rfcamd-bench [--quick] --replay-memory\n");
            return 2;
        }
    }
    if (n_browsers) return browsers(quick, rle_given ? rle : 50, n_browsers);
    if (replay) return replay_memory(quick);
    if (fair) return fairness(quick, rle, png, burst, replay_cam);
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
    const auto r = [](double v, int digits) {
        const double k = std::pow(10.0, digits);
        return std::round(v * k) / k;
    };
    const nlohmann::ordered_json report = {
        {"benchmark", "rfcamd"},
        {"width", width},
        {"height", height},
        {"fps_configured", r(fps, 1)},
        {"fps_served", r(frames > 1 && secs > 0 ? (frames - 1) / secs : 0.0, 2)},
        {"frames", frames},
        {"latency_ms",
         {{"from", "second frame's exposure end"},
          {"median", r(latency_ms[latency_ms.size() / 2], 2)},
          {"p99", r(latency_ms[std::min(latency_ms.size() - 1, latency_ms.size() * 99 / 100)], 2)}}},
        {"publish_to_client_ms",
         {{"median", r(publish_ms[publish_ms.size() / 2], 3)},
          {"p99", r(publish_ms[std::min(publish_ms.size() - 1, publish_ms.size() * 99 / 100)], 3)}}},
        {"rss_mib", r(static_cast<double>(rss) / 1024.0, 1)},
        {"rss_note", "benchmark process = daemon + one client"},
        {"status", nlohmann::ordered_json::parse(status, nullptr, false)},
    };
    std::printf("%s\n", daemon::json_text(report).c_str());
    return 0;
}
