// SPDX-License-Identifier: MIT
// rfcamd's serial console over a pty: help, status, set/save, garbage, capture, LED test, calibrate (through the
// daemon's own camera and MCU), while a client streams; no frame lit by a test or calibration duty is published.
#include "calibration_file.hpp"
#include "config.hpp"
#include "daemon_test_util.hpp"
#include "rfcam/pipeline/params.hpp"
#include "../pty_terminal.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <fcntl.h>
#include <fstream>
#include <map>
#include <mutex>
#include <poll.h>
#include <sstream>
#include <sys/stat.h>
#include <sys/wait.h>
#include <thread>

using namespace rfcam;

namespace {

#ifdef NDEBUG
constexpr int kWaitMs = 30000;
#else
constexpr int kWaitMs = 240000; // sanitizers: the renderer is ~20x slower
#endif

// The scene in view when `calibrate` runs: the virtual rig's white card.
constexpr const char* kCalibrationScene = "card";

/// The technician's end of a pty; rfcamd gets the slave path as console.device.
struct Terminal : rfcam::test_support::PtyTerminal {
    Terminal() : PtyTerminal(kWaitMs) {}
};

} // namespace

TEST_CASE("console: rfcamd's serial console on a pty, while a client keeps receiving frames") {
    const std::string dir = "/tmp/rfcamd-console-" + std::to_string(::getpid());
    std::system(("rm -rf " + dir + " && mkdir -p " + dir).c_str());
    const int port = 20000 + (::getpid() + 7919) % 20000;
    Terminal term;
    const std::string cfg = dir + "/rfcamd.toml";
    std::ofstream(cfg) << dtest::sim_config(320, 240, 10.0, port,
                                            "[console]\ndevice = \"" + term.slave + "\"\n[calibration]\nfile = \"" + dir +
                                                "/calibration.toml\"\n[pipeline]\nthreads = 1\n[virtual_rig]\nscene = \"" +
                                                kCalibrationScene + "\"\ntruth_log = \"" + dir + "/truth.txt\"\n");
    const std::string log = dir + "/log.txt";
    const pid_t pid = dtest::spawn_rfcamd(cfg, log);
    REQUIRE(pid > 0);
    term.until("rfcam> ", 0); // the greeting: the daemon is up

    // A subscriber counts frames on its own thread for the whole session.
    proto::StreamClient client;
    std::string err = "not tried";
    for (int i = 0; i < 100 && !err.empty(); ++i) {
        err = client.connect("127.0.0.1", port, 500);
        if (!err.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    REQUIRE_MESSAGE(err == "", dtest::slurp(log));
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    client.send(proto::SUBSCRIBE, opts);
    std::atomic<int> frames{0};
    std::atomic<bool> done{false};
    std::mutex metas_mutex;
    std::vector<proto::FrameMeta> metas; // every published frame's pair
    struct Joiner {
        std::atomic<bool>& done;
        std::thread t;
        ~Joiner() {
            done = true;
            if (t.joinable()) t.join();
        }
    } reader{done, std::thread([&] {
        while (!done) {
            proto::Message m;
            if (client.read(m, 500).empty() && m.header.type == proto::EDGE_FRAME) {
                proto::FrameMeta meta;
                std::vector<proto::Section> sections;
                if (proto::parse_edge_frame(m.payload, meta, sections).empty()) {
                    std::lock_guard lock(metas_mutex);
                    metas.push_back(meta);
                }
                ++frames;
            }
        }
    })};
    const auto frames_by = [&](int n, int ms) {
        for (int i = 0; i < ms / 20 && frames < n; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(20));
        return frames.load() >= n;
    };
    CHECK(frames_by(2, kWaitMs));

    std::string r = term.command("help");
    CHECK(r.find("calibrate [dry-run]") != std::string::npos);
    r = term.command("status");
    CHECK_MESSAGE(r.find("state: streaming, 320x240 at 10.0 fps, 8 LEDs") != std::string::npos, r);
    CHECK(r.find("mcu: link up") != std::string::npos);
    CHECK(r.find("calibration: none") != std::string::npos);

    // Garbage: binary noise, a very long line; the console still answers.
    r = term.command(std::string("\x01\x02\xfe\xff noise \x7f", 11));
    CHECK(r.find("non-printable byte(s), ignored") != std::string::npos);
    r = term.command(std::string(5000, 'x'));
    CHECK(r.find("error: line too long") != std::string::npos);

    // Configuration: a harmless key, validated, saved atomically with the previous file kept.
    r = term.command("get health.log_interval_s");
    CHECK(r.find("health.log_interval_s = 0") != std::string::npos);
    r = term.command("set health.log_interval_s -3");
    CHECK_MESSAGE(r.find("error: set: health.log_interval_s: must be in 0..86400 (got -3)") != std::string::npos, r);
    r = term.command("set camera.colour 3");
    CHECK(r.find("error: set: camera.colour: unknown key") != std::string::npos);
    r = term.command("set health.log_interval_s 45");
    CHECK(r.find("ok: health.log_interval_s = 45") != std::string::npos);
    r = term.command("save");
    CHECK(r.find("ok: saved " + cfg) != std::string::npos);
    daemon::DaemonConfig saved;
    CHECK(daemon::load_daemon_config(cfg, saved) == "");
    CHECK(saved.health.log_interval_s == 45);
    CHECK(saved.console.device == term.slave);
    struct stat st{};
    CHECK(::stat((cfg + ".prev").c_str(), &st) == 0);

    // Capture: the newest published M1.
    r = term.command("capture " + dir + "/m1.png");
    CHECK_MESSAGE(r.find("ok: wrote " + dir + "/m1.png (320x240, pattern H") != std::string::npos, r);
    CHECK(::stat((dir + "/m1.png").c_str(), &st) == 0);

    // An LED test holds the stream; `led off` resumes it.
    r = term.command("led 3 g 0.25");
    CHECK_MESSAGE(r.find("ok: ") != std::string::npos, r);
    r = term.command("status");
    CHECK(r.find("led test: LED 3 G at 0.25 (stream held)") != std::string::npos);
    r = term.command("led off");
    CHECK(r.find("ok") != std::string::npos);
    const int before_calibration = frames;

    // An exposure the frame period (100 ms) cannot hold: refused at the first
    // capture, the stream's exposure and patterns put back, streaming again.
    r = term.command("calibrate exposure-ms=150");
    REQUIRE_MESSAGE(r.find("ok: calibration started") != std::string::npos, r);
    {
        const std::size_t at = term.seen.size();
        const std::string out = term.until("rfcam> ", at);
        CHECK_MESSAGE(out.find("[calibrate] refused: capture failed (the ambient frame): exposure 150.000 ms not applied") !=
                          std::string::npos,
                      out);
    }
    r = term.command("status");
    CHECK_MESSAGE(r.find("state: streaming") != std::string::npos, r);
    CHECK(r.find("led test: off") != std::string::npos);

    // INFO, from a client of its own (the subscriber's socket is the reader thread's).
    proto::StreamClient info_client;
    REQUIRE(info_client.connect("127.0.0.1", port, 3000) == "");
    const auto get_info = [&] {
        std::string text;
        REQUIRE(info_client.request_json(proto::GET_INFO, text, 3000) == "");
        return text;
    };
    const std::string info_before = get_info(); // what INFO says of the extractor before the calibration
    // Calibrate through the daemon's own stream: every capture lit by the
    // duties the routine asks for, on the virtual rig's camera (a small sweep:
    // 2 duty steps, no uncalibrated measurement, to keep the test short).
    const auto t_calibrate = std::chrono::steady_clock::now();
    r = term.command("calibrate levels=2 naive=off");
    REQUIRE_MESSAGE(r.find("ok: calibration started") != std::string::npos, r);
    r = term.command("status");
    CHECK(r.find("state: calibrating") != std::string::npos);
    const std::size_t from = term.seen.size();
    const std::string progress = term.until("rfcam> ", from, 3 * kWaitMs); // the summary line ends with a prompt
    MESSAGE("calibrate took " << std::chrono::duration<double>(std::chrono::steady_clock::now() - t_calibrate).count()
                              << " s");
    REQUIRE_MESSAGE(progress.find("[calibrate] done") != std::string::npos, progress << dtest::slurp(log));
    CHECK(progress.find("[calibrate] sweep R, all LEDs") != std::string::npos);
    CHECK(progress.find("[calibrate] uploaded: patterns H and H-bar") != std::string::npos);
    // Every LED within 3 degrees, as the routine measured it.
    int leds_reported = 0;
    for (std::size_t at = progress.find("[calibrate] LED "); at != std::string::npos;
         at = progress.find("[calibrate] LED ", at + 1)) {
        const std::size_t e = progress.find("hue error ", at), nl = progress.find('\n', at);
        if (e == std::string::npos || e > nl) continue; // a fit line, not a result line
        const double err_deg = std::stod(progress.substr(e + 10));
        CHECK_MESSAGE(err_deg <= 3.0, progress.substr(at, progress.find("\n", at) - at));
        ++leds_reported;
    }
    CHECK(leds_reported == 8);
    calib::CalibrationData cal;
    REQUIRE(calib::load_calibration_file(dir + "/calibration.toml", cal) == "");
    CHECK(cal.leds.size() == 8);
    // The extractor takes the calibration's noise curve and ring chroma at once, not at the next start.
    REQUIRE_MESSAGE(!cal.noise.empty(), progress);
    CHECK_MESSAGE(progress.find("the extractor's noise curve (measured, " + std::to_string(cal.noise.level.size()) +
                                " levels") != std::string::npos,
                  progress);
    const float chroma = ring_chroma_from_saturation(cal.saturation);
    CHECK(chroma < 0.999f); // a calibrated ring is less saturated than the ideal one: the value changes
    std::string info = get_info(); // the extraction thread takes it with the next pair
    for (int i = 0; i < 100 && info.find("\"noise_curve\": \"calibration\"") == std::string::npos; ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        info = get_info();
    }
    CHECK_MESSAGE(info.find("\"noise_curve\": \"calibration\"") != std::string::npos, info);
    CHECK_MESSAGE(std::abs(proto::json_number(info, "ring_chroma", -1.0) - chroma) < 1e-4, info);
    CHECK(info_before.find("\"noise_curve\": \"calibration\"") == std::string::npos);
    CHECK(std::abs(proto::json_number(info_before, "ring_chroma", -1.0) - 1.0) < 1e-6);
    r = term.command("status");
    CHECK(r.find("calibration: " + cal.created_utc) != std::string::npos);
    r = term.command("health");
    CHECK(r.find("console.uploads 1") != std::string::npos);

    // Streaming went on through all of it (and after the upload).
    CHECK_MESSAGE(frames_by(before_calibration + 3, kWaitMs), dtest::slurp(log));
    CHECK(::kill(pid, 0) == 0);

    done = true;
    reader.t.join();
    client.close();
    ::kill(pid, SIGTERM);
    int status = 0;
    ::waitpid(pid, &status, 0);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    // The log names the console it served.
    const std::string text = dtest::slurp(log);
    CHECK(text.find("serial console on " + term.slave) != std::string::npos);

    // No frame lit by the calibration's duties was published: the sensor
    // sequences it captured (the log names them) are in no published pair, and
    // every pair before them holds M1 and M2 light (the rig's truth).
    const std::string tag = "calibration finished (";
    const std::size_t at = text.find(tag);
    REQUIRE_MESSAGE(at != std::string::npos, text);
    const std::size_t seqs = text.find("sensor sequences ", at);
    REQUIRE(seqs != std::string::npos);
    const std::string range = text.substr(seqs + 17, text.find(')', seqs) - seqs - 17);
    const std::uint64_t first = std::stoull(range.substr(0, range.find(".."))),
                        last = std::stoull(range.substr(range.find("..") + 2));
    CHECK(last > first);
    std::map<std::uint64_t, std::string> truth;
    std::istringstream tl(dtest::slurp(dir + "/truth.txt"));
    for (std::string line; std::getline(tl, line);) {
        std::istringstream ls(line);
        std::uint64_t seq;
        std::string pattern;
        ls >> seq >> pattern;
        truth[seq] = pattern;
    }
    int before = 0, bad = 0, during = 0;
    {
        std::lock_guard lock(metas_mutex);
        for (const auto& m : metas) {
            const std::uint64_t lo = std::min(m.m1_sequence, m.m2_sequence), hi = std::max(m.m1_sequence, m.m2_sequence);
            if (hi >= first && lo <= last) ++during; // a pair spanning or inside the calibration
            if (hi < first) {
                ++before;
                if (truth[m.m1_sequence] != "M1" || truth[m.m2_sequence] != "M2") ++bad;
            }
        }
    }
    CHECK(before > 0);
    CHECK(bad == 0);
    CHECK(during == 0);
    // The calibration's frames were lit by its duties, neither pattern's.
    int calib_none = 0;
    for (std::uint64_t q = first; q <= last; ++q) calib_none += truth[q] == "none" ? 1 : 0;
    CHECK(calib_none > 0);
    std::system(("rm -rf " + dir).c_str());
}

TEST_CASE("console: a configured console that does not open is a startup error naming the path") {
    const std::string dir = "/tmp/rfcamd-console-missing-" + std::to_string(::getpid());
    std::system(("mkdir -p " + dir).c_str());
    const std::string cfg = dir + "/rfcamd.toml";
    std::ofstream(cfg) << dtest::sim_config(160, 120, 10.0, 0, "[console]\ndevice = \"/dev/nonexistent-ttyGS9\"\n");
    const std::string log = dir + "/log.txt";
    const std::string cmd = std::string(RFCAMD_CMD) + " --config " + cfg + " > " + log + " 2>&1";
    const int rc = std::system(cmd.c_str());
    CHECK(WEXITSTATUS(rc) == 1);
    CHECK_MESSAGE(dtest::slurp(log).find("console.device: ") != std::string::npos, dtest::slurp(log));
    CHECK(dtest::slurp(log).find("/dev/nonexistent-ttyGS9") != std::string::npos);
    std::system(("rm -rf " + dir).c_str());
}
