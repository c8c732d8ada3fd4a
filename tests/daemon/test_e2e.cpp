// SPDX-License-Identifier: MIT
// End to end: rfcamd on the virtual rig with faults, a subscriber gets >= 60 consecutive edge frames
// that match the scene's ground truth, none from a bad pair, and the dropped count says so.
#include "../appliance/run_tool.hpp" // TempDir, write_text
#include "daemon_test_util.hpp"
#include "edge_score.hpp"
#include "image_io.hpp"
#include "rfcam/rig/capture.hpp"
#include "rfcam/rig/ground_truth.hpp"
#include "rfcam/rig/scene.hpp"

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
constexpr int kReadMs = 5000;
#else
// Unoptimized with sanitizers the renderer is ~20x slower: a slower rig, same checks.
constexpr double kFps = 4.0;
constexpr int kReadMs = 20000;
#endif

/// Reads messages until the next EDGE_FRAME (at most 100): its metadata and, with `m1`, its M1 section's bytes.
void next_edge_frame(proto::StreamClient& client, proto::FrameMeta& meta, std::vector<std::uint8_t>* m1 = nullptr) {
    for (int n = 0; n < 100; ++n) {
        proto::Message m;
        REQUIRE(client.read(m, 20000) == "");
        if (m.header.type != proto::EDGE_FRAME) continue;
        std::vector<proto::Section> sections;
        REQUIRE(proto::parse_edge_frame(m.payload, meta, sections) == "");
        if (m1)
            for (const auto& s : sections)
                if (s.kind == proto::SEC_M1) m1->assign(s.data.begin(), s.data.end());
        return;
    }
    FAIL("no EDGE_FRAME in 100 messages");
}

} // namespace

TEST_CASE("e2e: rfcamd on the virtual rig under faults serves only verified pairs that match the truth") {
    const std::string dir = "/tmp/rfcamd-e2e-" + std::to_string(::getpid());
    std::system(("mkdir -p " + dir).c_str());
    const int port = 20000 + ::getpid() % 20000;
    const std::string cfg = dir + "/sim.toml";
    // config/sim.toml's settings, with more faults and a truth log.
    std::ofstream(cfg) << dtest::sim_config(640, 480, kFps, port,
                                            "[virtual_rig]\nscene = \"bin\"\nseed = 1\ntruth_log = \"" + dir +
                                                "/truth.txt\"\n[virtual_rig.faults]\ndrop_every = 11\n"
                                                "wrong_pattern_every = 23\njitter_every = 29\njitter_us = 15000\n"
                                                "[pipeline]\nthreads = 2\n");
    const pid_t pid = dtest::spawn_rfcamd(cfg, dir + "/log.txt");
    REQUIRE(pid > 0);

    proto::StreamClient client;
    std::string err = "not tried";
    for (int i = 0; i < 300 && !err.empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        err = client.connect("127.0.0.1", port, 500);
    }
    REQUIRE_MESSAGE(err == "", dtest::slurp(dir + "/log.txt"));
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    client.send(proto::SUBSCRIBE, opts);

    // Ground truth of the scene the rig renders.
    sim::SceneRequest req;
    req.name = "bin";
    req.seed = 1;
    req.width = 640;
    req.height = 480;
    req.size_given = true;
    sim::Scene scene;
    REQUIRE(sim::make_scene(req, scene) == "");
    sim::GroundTruth gt;
    REQUIRE(sim::compute_ground_truth(scene, sim::RingModel::regular(8, 30.0), gt) == "");

    constexpr int kFrames = 64;
    std::vector<proto::FrameMeta> metas;
    std::vector<double> f1;
    std::uint64_t previous_id = 0;
    int consecutive = 0, best_run = 0;
    for (int n = 0; n < 400 && best_run < kFrames; ++n) {
        proto::Message m;
        REQUIRE_MESSAGE(client.read(m, kReadMs) == "", dtest::slurp(dir + "/log.txt"));
        if (m.header.type != proto::EDGE_FRAME) continue;
        proto::FrameMeta meta;
        std::vector<proto::Section> sections;
        REQUIRE(proto::parse_edge_frame(m.payload, meta, sections) == "");
        Plane<std::uint8_t> labels;
        REQUIRE(proto::decode_labels(meta, sections.at(0), labels) == "");
        consecutive = previous_id && meta.frame_id == previous_id + 1 ? consecutive + 1 : 1;
        best_run = std::max(best_run, consecutive);
        previous_id = meta.frame_id;
        metas.push_back(meta);
        const EdgeScore s = score_edges(labels.view(), gt.edges.view(), gt.labels.view(), 8, 2.0);
        f1.push_back(s.f1);
    }
    CHECK(best_run >= kFrames);
    {
        // INFO says where the noise curve came from: the first pair's estimate (no curve configured).
        proto::StreamClient info;
        REQUIRE(info.connect("127.0.0.1", port, 500) == "");
        std::string text;
        REQUIRE(info.request_json(proto::GET_INFO, text, 3000) == "");
        CHECK(text.find("\"noise_curve\": \"estimated\"") != std::string::npos);
    }

    // Stop: SIGTERM ends it within 3 s.
    const auto t0 = std::chrono::steady_clock::now();
    ::kill(pid, SIGTERM);
    int status = 0;
    bool exited = false;
    for (int i = 0; i < 60 && !exited; ++i) {
        exited = ::waitpid(pid, &status, WNOHANG) == pid;
        if (!exited) std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    if (!exited) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, &status, 0);
    }
    CHECK(exited);
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(3));
    CHECK((WIFEXITED(status) && WEXITSTATUS(status) == 0));

    // The rig's truth: which pattern's light each sensor frame held, and which it delivered.
    std::map<std::uint64_t, std::string> truth;
    int lost = 0, repeats = 0;
    std::string prev;
    std::istringstream tl(dtest::slurp(dir + "/truth.txt"));
    for (std::string line; std::getline(tl, line);) {
        std::istringstream ls(line);
        std::uint64_t seq;
        std::string pattern;
        int delivered;
        ls >> seq >> pattern >> delivered;
        truth[seq] = pattern;
        lost += delivered ? 0 : 1;
        repeats += pattern == prev ? 1 : 0;
        prev = pattern;
    }
    CHECK(lost > 0);    // drops were injected
    CHECK(repeats > 0); // and wrong-pattern frames
    int bad_pairs = 0;
    for (const auto& m : metas)
        if (truth[m.m1_sequence] != "M1" || truth[m.m2_sequence] != "M2") ++bad_pairs;
    CHECK(bad_pairs == 0);
    REQUIRE(!metas.empty());
    CHECK(metas.back().dropped_frames >= static_cast<std::uint64_t>(lost) * metas.size() / (truth.size() + 1));
    CHECK(metas.back().dropped_frames > 0);
    double worst = 1.0, mean = 0.0;
    for (double v : f1) worst = std::min(worst, v), mean += v / static_cast<double>(f1.size());
    MESSAGE("F1 over " << f1.size() << " frames: mean " << mean << ", worst " << worst << "; dropped "
                       << metas.back().dropped_frames << ", rig lost " << lost << ", pattern repeats " << repeats);
    CHECK(worst >= 0.85);
    // Neither a calibration nor the rig file has a noise curve: the first pair's estimate replaced the default's.
    const std::string log = dtest::slurp(dir + "/log.txt");
    CHECK(log.find("noise curve: to be estimated from the first frame pair") != std::string::npos);
    CHECK(log.find("noise curve: estimated from frames") != std::string::npos);
    std::system(("rm -rf " + dir).c_str());
}

TEST_CASE("rfcamd average_pairs: each frame from the mean of K disjoint pairs, counted in STATUS and INFO") {
    constexpr int kPairs = 3;
    auto d = dtest::start_daemon("[http]\nenabled = false\n[virtual_rig]\nscene = \"bin\"\nseed = 1\n[pipeline]\naverage_pairs = " +
                                 std::to_string(kPairs) + "\n");
    proto::StreamClient client;
    REQUIRE(client.connect("127.0.0.1", d->port()) == "");
    std::vector<std::uint8_t> opts;
    proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
    client.send(proto::SUBSCRIBE, opts);
    std::vector<proto::FrameMeta> metas(4);
    for (proto::FrameMeta& meta : metas) next_edge_frame(client, meta);
    // Consecutive frames are K pairs, 2 K sensor frames, apart at least (more where a pair was
    // skipped or dropped).
    for (std::size_t i = 1; i < metas.size(); ++i) {
        const auto newer = [](const proto::FrameMeta& m) { return std::max(m.m1_sequence, m.m2_sequence); };
        CHECK(newer(metas[i]) >= newer(metas[i - 1]) + 2 * kPairs);
        CHECK(metas[i].frame_id == metas[i - 1].frame_id + 1);
    }
    const std::string status = d->status_json();
    auto count = [&](const std::string& key) {
        const std::size_t at = status.find("\"" + key + "\": ");
        REQUIRE(at != std::string::npos);
        return std::stoull(status.substr(at + key.size() + 4));
    };
    CHECK(count("pairs_averaged") >= kPairs * count("frames_published"));
    CHECK(count("average_restarts") == 0); // the virtual rig's scene stands still
    std::string info;
    proto::StreamClient c2;
    REQUIRE(c2.connect("127.0.0.1", d->port()) == "");
    REQUIRE(c2.request_json(proto::GET_INFO, info, 3000) == "");
    CHECK(info.find("\"average_pairs\": 3") != std::string::npos);
}

TEST_CASE("rfcamd average_pairs: a scene that moves begins the mean again and its pair is published alone") {
    // A replay of 16 frames: three pairs of one bin, then five of another (the parts moved).
    test::TempDir dir;
    const int w = 160, h = 120;
    for (int s : {1, 2}) {
        sim::SimConfig cfg = sim::default_config("bin", static_cast<std::uint64_t>(s));
        cfg.scene.width = w, cfg.scene.height = h, cfg.scene.size_given = true;
        sim::CaptureSet cap;
        REQUIRE(sim::render_capture_set(cfg, cap, {false, false, false}).empty());
        REQUIRE(save_color_png(dir / ("m1-" + std::to_string(s) + ".png"), cap.m1).empty());
        REQUIRE(save_color_png(dir / ("m2-" + std::to_string(s) + ".png"), cap.m2).empty());
    }
    std::string manifest = "fps = 10.0\nloop = false\n";
    for (int i = 0; i < 16; ++i)
        manifest += "[[frame]]\nfile = \"m" + std::to_string(1 + i % 2) + "-" + std::to_string(i < 6 ? 1 : 2) +
                    ".png\"\nslot = " + std::to_string(i % 2) + "\n";
    test::write_text(dir / "manifest.toml", manifest);
    daemon::DaemonConfig c;
    REQUIRE(parse_daemon_config("[camera]\nbackend = \"replay\"\nreplay_dir = \"" + dir.path.string() +
                                    "\"\nwidth = 160\nheight = 120\nfps = 10.0\n[rig]\nfile = \"" RFCAM_SOURCE_DIR
                                    "/config/rig-8.toml\"\n[led]\nlink = \"replay\"\n[http]\nenabled = false\n"
                                    "[server]\nbind = \"127.0.0.1\"\nport = 0\n"
                                    "[pipeline]\nestimate_noise = false\naverage_pairs = 2\n",
                                "test.toml", ".", c) == "");
    REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
    c.log_level = "warn";
    daemon::Daemon d(std::move(c));
    REQUIRE_MESSAGE(d.start() == 0, d.error());
    auto count = [&](const std::string& key) {
        const std::string status = d.status_json();
        const std::size_t at = status.find("\"" + key + "\": ");
        REQUIRE(at != std::string::npos);
        return std::stoull(status.substr(at + key.size() + 4));
    };
    for (int i = 0; i < 100 && count("frames_captured") < 16; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    // The last pairs' extraction (seconds under an emulator).
    for (int i = 0; i < 100 && count("frames_published") < 4; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(100));
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    CHECK(count("frames_captured") == 16);
    // Pairs (0, 1) ... (14, 15) are taken, every other one of the 15 the pairer forms. The mean
    // of (0, 1) and (2, 3) is published; (4, 5) begins the next, which (6, 7), the moved bin, begins
    // again and is published alone; then the means of (6, 7) with (8, 9) and of (10, 11) with
    // (12, 13); (14, 15) waits for its partner.
    CHECK(count("average_restarts") == 1);
    CHECK(count("pairs_averaged") == 8);
    CHECK(count("frames_published") == 4);
}

TEST_CASE("rfcamd takes the camera's colour matrix out of its frames: the tuned camera's M1 is the identity matrix's") {
    // The virtual rig without noise reports the matrix its ISP applied, as libcamera's metadata does.
    auto first_m1 = [](const std::string& camera_keys, const std::string& isp, const std::string& says) {
        daemon::DaemonConfig c;
        const std::string text = "[camera]\nbackend = \"virtual-rig\"\nwidth = 160\nheight = 120\nfps = 20\n" + camera_keys +
                                 "[rig]\nfile = \"" RFCAM_SOURCE_DIR "/config/rig-8.toml\"\n[health]\nlog_interval_s = 0\n"
                                 "[server]\nbind = \"127.0.0.1\"\nport = 0\n[http]\nenabled = false\n"
                                 "[virtual_rig]\nscene = \"print\"\nnoise = false\nisp = \"" + isp + "\"\n";
        REQUIRE(parse_daemon_config(text, "test.toml", ".", c) == "");
        REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
        c.log_level = "warn";
        daemon::Daemon d(std::move(c));
        REQUIRE_MESSAGE(d.start() == 0, d.error());
        proto::StreamClient client;
        REQUIRE(client.connect("127.0.0.1", d.port()) == "");
        std::vector<std::uint8_t> opts;
        proto::put_frame_options(opts, {proto::ENC_RLE, proto::OPT_M1, proto::ENC_RAW});
        client.send(proto::SUBSCRIBE, opts);
        std::vector<std::uint8_t> m1;
        proto::FrameMeta meta;
        next_edge_frame(client, meta, &m1);
        std::string info;
        proto::StreamClient c2;
        REQUIRE(c2.connect("127.0.0.1", d.port()) == "");
        REQUIRE(c2.request_json(proto::GET_INFO, info, 3000) == "");
        CAPTURE(info);
        CHECK(info.find("\"colour_matrix\": \"" + says + "\"") != std::string::npos);
        if (says == "none reported") CHECK(info.find("\"colour_matrix_values\": null") != std::string::npos);
        else if (says != "identity") CHECK(info.find("2.046") != std::string::npos);
        d.stop();
        return m1;
    };
    const auto identity = first_m1("", "imx296-identity", "identity");
    const auto unmixed = first_m1("", "imx296", "taken out");
    const auto kept = first_m1("unmix_colour = false\n", "imx296", "left in");
    (void)first_m1("", "none", "none reported");
    REQUIRE(identity.size() == 160u * 120u * 3u);
    REQUIRE(unmixed.size() == identity.size());
    REQUIRE(kept.size() == identity.size());
    int worst = 0;
    double kept_diff = 0.0;
    for (std::size_t i = 0; i < identity.size(); ++i) {
        worst = std::max(worst, std::abs(unmixed[i] - identity[i]));
        kept_diff += std::abs(kept[i] - identity[i]);
    }
    CHECK(worst <= 2); // the 8-bit codes' rounding through the matrix and back
    CHECK(kept_diff / static_cast<double>(identity.size()) > 3.0); // the print's colours, saturated by the matrix
}
