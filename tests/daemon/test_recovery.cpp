// SPDX-License-Identifier: MIT
// Recovery (issue 12, fault 1): rfcamd, a child process on the virtual rig, is stopped (SIGSTOP) for
// longer than the MCU's host timeout, so the firmware core's host-silence safety turns the LEDs
// off; after SIGCONT the daemon must re-arm the MCU and publish frames again within 2 s, none
// mis-paired. Likewise an MCU reset mid-stream. STATUS must say what happened.
#include "config.hpp"
#include "daemon.hpp"
#include "daemon_test_util.hpp"
#include "rfcam/camera/clock.hpp"
#include "rfcam/camera/virtual_rig_camera.hpp"

#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <sstream>
#include <sys/wait.h>
#include <thread>

using namespace rfcam;

namespace {

#ifdef NDEBUG
constexpr double kFps = 15.0;
constexpr int kStartupMs = 30000;
#else
// Unoptimized with sanitizers the renderer is ~20x slower: a slower rig, same checks.
constexpr double kFps = 4.0;
constexpr int kStartupMs = 120000;
#endif
constexpr std::uint64_t kRecoveryLimitNs = 2'000'000'000ull; // frames again within 2 s

/// A string value of a flat JSON document ("key": "value"), or "".
std::string json_string(const std::string& json, const std::string& key) {
    const std::string k = "\"" + key + "\": \"";
    const auto p = json.find(k);
    if (p == std::string::npos) return {};
    const auto e = json.find('"', p + k.size());
    return e == std::string::npos ? std::string() : json.substr(p + k.size(), e - p - k.size());
}

struct Received {
    proto::FrameMeta meta;
    std::uint64_t arrived_ns = 0; // CLOCK_BOOTTIME, the daemon's clock
};

/// A daemon child on the virtual rig, its subscriber, and the frames it got.
class DaemonChild {
public:
    DaemonChild(const std::string& name, int port_offset, const std::string& faults, int stall_frames) {
        dir_ = "/tmp/rfcamd-recovery-" + name + "-" + std::to_string(::getpid());
        std::system(("mkdir -p " + dir_).c_str());
        port_ = 20000 + (::getpid() + port_offset) % 20000;
        const std::string cfg = dir_ + "/sim.toml";
        std::string text = dtest::sim_config(320, 240, kFps, port_,
                                             "[virtual_rig]\nscene = \"bin\"\nseed = 1\ntruth_log = \"" + dir_ +
                                                 "/truth.txt\"\n[virtual_rig.faults]\n" + faults +
                                                 "\n[led]\nhost_timeout_ms = 2000\n[pipeline]\nthreads = 2\n");
        const std::string health = "[health]\n";
        text.insert(text.find(health) + health.size(), "stall_frames = " + std::to_string(stall_frames) + "\n");
        std::ofstream(cfg) << text;
        pid_ = dtest::spawn_rfcamd(cfg, log_path());
    }
    ~DaemonChild() {
        if (pid_ > 0) {
            ::kill(pid_, SIGCONT);
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        std::system(("rm -rf " + dir_).c_str());
    }
    [[nodiscard]] std::string log_path() const { return dir_ + "/log.txt"; }
    [[nodiscard]] std::string log() const { return dtest::slurp(log_path()); }
    [[nodiscard]] pid_t pid() const { return pid_; }

    /// Connects (retrying while the daemon starts) and subscribes. Empty on success.
    std::string subscribe(int timeout_ms) {
        client_.close();
        std::string err = "not tried";
        for (int waited = 0; waited < timeout_ms && !err.empty(); waited += 100) {
            err = client_.connect("127.0.0.1", port_, 500);
            if (!err.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
        }
        if (!err.empty()) return err;
        std::vector<std::uint8_t> opts;
        proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
        if (client_.send(proto::SUBSCRIBE, opts) == 0) return client_.error();
        return {};
    }

    /// Reads until `until` says stop or `timeout_ms` passes with no frame. Every frame is kept.
    /// A closed subscription is opened again (the daemon may drop a client across a long stop).
    template <class Until>
    std::string read_frames(int timeout_ms, Until until) {
        for (;;) {
            proto::Message m;
            if (auto e = client_.read(m, timeout_ms); !e.empty()) {
                if (reconnects_++ < 3 && subscribe(3000).empty()) continue;
                return e;
            }
            if (m.header.type != proto::EDGE_FRAME) continue;
            Received r;
            std::vector<proto::Section> sections;
            if (auto e = proto::parse_edge_frame(m.payload, r.meta, sections); !e.empty()) return e;
            r.arrived_ns = camera::boottime_ns();
            frames_.push_back(r);
            if (until(r)) return {};
        }
    }

    std::string status() {
        proto::StreamClient c;
        if (auto e = c.connect("127.0.0.1", port_, 3000); !e.empty()) return "connect: " + e;
        std::string json;
        if (auto e = c.request_json(proto::GET_STATUS, json); !e.empty()) return "status: " + e;
        return json;
    }

    /// Waits up to `timeout_ms` for the daemon to exit by itself; its exit status, or -1.
    int wait_exit(int timeout_ms) {
        int status = 0;
        for (int waited = 0; waited < timeout_ms; waited += 50) {
            if (::waitpid(pid_, &status, WNOHANG) == pid_) {
                pid_ = -1;
                return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        return -1;
    }

    /// SIGTERM; true when it exited 0 within 5 s.
    bool terminate() {
        client_.close();
        ::kill(pid_, SIGTERM);
        int status = 0;
        bool exited = false;
        for (int i = 0; i < 100 && !exited; ++i) {
            exited = ::waitpid(pid_, &status, WNOHANG) == pid_;
            if (!exited) std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        if (!exited) return false;
        pid_ = -1;
        return WIFEXITED(status) && WEXITSTATUS(status) == 0;
    }

    /// Frames whose M1 or M2 sensor frame did not hold that pattern's light (the rig's truth).
    [[nodiscard]] int mispaired() const {
        std::map<std::uint64_t, std::string> truth;
        std::istringstream tl(dtest::slurp(dir_ + "/truth.txt"));
        for (std::string line; std::getline(tl, line);) {
            std::istringstream ls(line);
            std::uint64_t seq;
            std::string pattern;
            if (ls >> seq >> pattern) truth[seq] = pattern;
        }
        int bad = 0;
        for (const auto& f : frames_)
            if (truth[f.meta.m1_sequence] != "M1" || truth[f.meta.m2_sequence] != "M2") ++bad;
        return bad;
    }
    [[nodiscard]] const std::vector<Received>& frames() const { return frames_; }

private:
    std::string dir_;
    int port_ = 0;
    pid_t pid_ = -1;
    proto::StreamClient client_;
    std::vector<Received> frames_;
    int reconnects_ = 0;
};

/// Stops the daemon for `stop_s` seconds, then requires 20 frames exposed after SIGCONT, the
/// first within 2 s of it, none mis-paired, and STATUS saying what happened.
void stop_and_resume(int stop_s, const std::string& name, int port_offset) {
    // stall_frames = 30 (2 s): the stop is longer, but time the daemon was stopped is not a stall.
    DaemonChild rig(name, port_offset, "drop_every = 0", 30);
    REQUIRE_MESSAGE(rig.subscribe(kStartupMs) == "", rig.log());
    int n = 0;
    REQUIRE_MESSAGE(rig.read_frames(kStartupMs, [&](const Received&) { return ++n >= 10; }) == "", rig.log());

    REQUIRE(::kill(rig.pid(), SIGSTOP) == 0);
    std::this_thread::sleep_for(std::chrono::seconds(stop_s));
    const std::uint64_t resumed_ns = camera::boottime_ns();
    REQUIRE(::kill(rig.pid(), SIGCONT) == 0);

    // Frames published before the stop may still be in the socket: a new frame is one whose
    // both exposures started after SIGCONT.
    std::uint64_t first_new_ns = 0;
    int fresh = 0;
    const std::string err = rig.read_frames(10000, [&](const Received& r) {
        if (r.meta.m1_timestamp_ns > resumed_ns && r.meta.m2_timestamp_ns > resumed_ns) {
            if (!first_new_ns) first_new_ns = r.arrived_ns;
            ++fresh;
        }
        return fresh >= 20;
    });
    const std::uint64_t recovery_ns = first_new_ns ? first_new_ns - resumed_ns : UINT64_MAX;
    MESSAGE(stop_s << " s SIGSTOP: first frame exposed after SIGCONT arrived "
                   << (first_new_ns ? std::to_string(static_cast<double>(recovery_ns) / 1e6) + " ms" : "never")
                   << " after it; " << rig.frames().size() << " frames in all");
    CHECK_MESSAGE(err == "", err << "\n" << rig.log());
    CHECK_MESSAGE(recovery_ns < kRecoveryLimitNs, rig.log());
    CHECK(fresh >= 20);

    const std::string status = rig.status();
    INFO(status);
    CHECK(json_string(status, "fault") == "none");
    CHECK(json_string(status, "link") == "up");
    CHECK(proto::json_number(status, "recoveries", -1) >= 1);
    CHECK(proto::json_number(status, "host_silence", -1) >= 1);
    CHECK(proto::json_number(status, "last_frame_age_ms", -1) >= 0);
    CHECK(proto::json_number(status, "last_frame_age_ms", 1e9) < 1000);

    CHECK(rig.terminate());
    CHECK(rig.mispaired() == 0);
}

} // namespace

TEST_CASE("recovery: rfcamd stopped 5 s (SIGSTOP/SIGCONT) re-arms the MCU, frames within 2 s, none mis-paired") {
    stop_and_resume(5, "stop5", 101);
}

TEST_CASE("recovery: rfcamd stopped 30 s (SIGSTOP/SIGCONT) re-arms the MCU, frames within 2 s, none mis-paired") {
    stop_and_resume(30, "stop30", 202);
}

TEST_CASE("recovery: an MCU reset mid-stream: frames again within 2 s, none mis-paired, STATUS counts it") {
    constexpr std::uint64_t kResetAt = 60; // sensor sequence before which the firmware core reboots
    DaemonChild rig("reset", 303, "mcu_reset_at = [" + std::to_string(kResetAt) + "]", 90);
    REQUIRE_MESSAGE(rig.subscribe(kStartupMs) == "", rig.log());
    int after = 0;
    const std::string err = rig.read_frames(10000, [&](const Received& r) {
        after += std::min(r.meta.m1_sequence, r.meta.m2_sequence) >= kResetAt ? 1 : 0;
        return after >= 20;
    });
    CHECK_MESSAGE(err == "", err << "\n" << rig.log());
    // The gap the reset left: from the last frame exposed before it to the first exposed after it.
    std::uint64_t last_before = 0, first_after = 0;
    for (const auto& f : rig.frames()) {
        const std::uint64_t lo = std::min(f.meta.m1_sequence, f.meta.m2_sequence);
        const std::uint64_t hi = std::max(f.meta.m1_sequence, f.meta.m2_sequence);
        if (hi < kResetAt) last_before = f.arrived_ns;
        if (lo >= kResetAt && !first_after) first_after = f.arrived_ns;
    }
    REQUIRE(last_before > 0);
    REQUIRE(first_after > 0);
    MESSAGE("MCU reset: " << static_cast<double>(first_after - last_before) / 1e6
                          << " ms from the last frame before it to the first after it");
    CHECK_MESSAGE(first_after - last_before < kRecoveryLimitNs, rig.log());
    CHECK(after >= 20);

    const std::string status = rig.status();
    INFO(status);
    CHECK(proto::json_number(status, "resets", -1) == 1);
    CHECK(json_string(status, "fault") == "none");
    CHECK(proto::json_number(status, "recoveries", -1) >= 1);
    CHECK(proto::json_number(status, "mcu_reset", -1) >= 1);
    CHECK(proto::json_number(status, "last_frame_age_ms", 1e9) < 1000);
    CHECK(rig.terminate());
    CHECK(rig.mispaired() == 0);
}

TEST_CASE("recovery: nothing published for health.stall_frames periods: unhealthy, rfcamd exits 1 for a restart") {
    // The sensor loses every frame: the MCU runs (nothing to re-arm) but nothing is ever published.
    DaemonChild rig("stall", 404, "drop_every = 1", 15);
    const auto t0 = std::chrono::steady_clock::now();
    const int code = rig.wait_exit(kStartupMs);
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    MESSAGE("rfcamd exited " << code << " after " << s << " s (stall limit 15 frames = 1 s)");
    CHECK_MESSAGE(code == 1, rig.log());
    CHECK_MESSAGE(rig.log().find("unhealthy") != std::string::npos, rig.log());
}

TEST_CASE("recovery: health.stall_frames is checked (default 90, 0 off)") {
    using rfcam::daemon::DaemonConfig;
    DaemonConfig c;
    CHECK(rfcam::daemon::parse_daemon_config("", "t.toml", ".", c) == "");
    CHECK(c.health.stall_frames == 90);
    CHECK(rfcam::daemon::parse_daemon_config("[health]\nstall_frames = 0\n", "t.toml", ".", c) == "");
    CHECK(c.health.stall_frames == 0);
    CHECK(rfcam::daemon::parse_daemon_config("[health]\nstall_frames = -1\n", "t.toml", ".", c)
              .find("t.toml: health.stall_frames: must be in") == 0);
}

TEST_CASE("recovery: a cut MCU link (3 s, commands unanswered): reconnect with backoff, frames again") {
    using namespace rfcam::daemon;
    DaemonConfig c;
    REQUIRE(parse_daemon_config(dtest::sim_config(320, 240, kFps, 0, "[led]\nhost_timeout_ms = 2000\n"), "test.toml", ".",
                                c) == "");
    REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
    c.log_level = "warn";
    Daemon d(std::move(c));
    REQUIRE_MESSAGE(d.start() == 0, d.error());
    const Health& h = d.health();
    auto wait_for = [](int timeout_ms, auto done) {
        for (int waited = 0; waited < timeout_ms && !done(); waited += 10)
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        return done();
    };
    REQUIRE(wait_for(kStartupMs, [&] { return h.frames_published >= 5; }));

    // Longer than the host timeout: the MCU faults (host silence) behind the cut as well.
    d.virtual_rig()->cut_mcu_wire(true);
    std::this_thread::sleep_for(std::chrono::seconds(3));
    const std::uint64_t mended_ns = camera::boottime_ns();
    d.virtual_rig()->cut_mcu_wire(false);
    const bool back = wait_for(15000, [&] { return h.last_published_ns > mended_ns; });
    const std::uint64_t first_ns = h.last_published_ns;
    MESSAGE("cut link: first frame published " << (back ? static_cast<double>(first_ns - mended_ns) / 1e6 : -1.0)
                                               << " ms after the wire was mended; " << h.mcu_recovery_failures.load()
                                               << " failed attempts before");
    REQUIRE(back);
    CHECK(first_ns - mended_ns < 6'000'000'000ull); // the backoff is at most 5 s
    const std::uint64_t published = h.frames_published;
    CHECK(wait_for(10000, [&] { return h.frames_published >= published + 10; }));
    CHECK(h.mcu_recoveries[static_cast<std::size_t>(RecoveryCause::LinkError)] >= 1);
    CHECK(h.mcu_recovery_failures >= 1);
    CHECK(h.mcu_armed);
    CHECK(h.mcu_fault == 0);
    CHECK(d.healthy());
    const std::string status = d.status_json();
    INFO(status);
    CHECK(json_string(status, "fault") == "none");
    CHECK(proto::json_number(status, "link_error", -1) >= 1);
    d.stop();
}
