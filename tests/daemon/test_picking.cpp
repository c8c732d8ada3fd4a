// SPDX-License-Identifier: MIT
// Bin picking in rfcamd: [picking] configuration, the POSES document, GET_POSES on the request
// handler, and the daemon's pose worker on the virtual rig's bin (poses against the scene's truth,
// not_ready before the first result, disabled, STATUS picking, a prompt stop), and `rfcam get --poses`.
#include "config.hpp"
#include "daemon.hpp"
#include "daemon_test_util.hpp"
#include "picking.hpp"
#include "pose_worker.hpp"
#include "stream_server.hpp"
#include "rfcam/pose/geometry.hpp"
#include "rfcam/rig/scene.hpp"

#include <doctest/doctest.h>
#include <nlohmann/json.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sys/wait.h>
#include <thread>
#include <unistd.h>

using namespace rfcam;
using namespace rfcam::daemon;
using json = nlohmann::json;

namespace {

#ifdef NDEBUG
constexpr double kFirstPosesS = 15.0; // about a second per 320x240 frame
constexpr double kStopMs = 1500.0;
#else
// Unoptimized with sanitizers the renderer and the matcher are ~20x slower.
constexpr double kFirstPosesS = 120.0;
constexpr double kStopMs = 10000.0;
#endif

std::string parse(const std::string& text, DaemonConfig* out = nullptr) {
    DaemonConfig c;
    auto e = parse_daemon_config(text, "t.toml", "/etc/rfcam", c);
    if (out) *out = std::move(c);
    return e;
}

struct TempFolder {
    std::string dir;
    TempFolder() {
        dir = (std::filesystem::temp_directory_path() / ("rfcam-picking-" + std::to_string(::getpid()))).string();
        std::filesystem::create_directories(dir);
    }
    ~TempFolder() { std::filesystem::remove_all(dir); }
    std::string write(const std::string& name, const std::string& text) const {
        std::ofstream(dir + "/" + name) << text;
        return dir + "/" + name;
    }
};

using Run = dtest::RunResult;
Run run(const std::string& cmd) { return dtest::run_command(cmd, 60); }

pose::M3 rows(const json& r) {
    pose::M3 m;
    for (int i = 0; i < 3; ++i)
        for (int j = 0; j < 3; ++j) m.m[i][j] = r[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)].get<double>();
    return m;
}

/// GET_POSES until it is answered with POSES (not_ready before the first result), up to `seconds`.
std::string wait_for_poses(proto::StreamClient& client, double seconds, int& not_ready) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<int>(seconds * 1000));
    std::string text;
    while (std::chrono::steady_clock::now() < end) {
        std::uint16_t code = 0;
        const std::string e = client.request_json(proto::GET_POSES, text, 3000, &code);
        if (e.empty()) return text;
        REQUIRE_MESSAGE(code == proto::E_NOT_READY, e);
        CHECK(e.find("not_ready: no poses yet") == 0);
        ++not_ready;
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return {};
}

} // namespace

TEST_CASE("picking config: defaults, good values, and every bad value names picking.KEY") {
    DaemonConfig c;
    REQUIRE(parse("", &c) == "");
    CHECK_FALSE(c.picking.enabled); // off unless asked for
    CHECK(c.picking.models.empty());
    CHECK(c.picking.tilt_steps == 5);
    CHECK(c.picking.depths_mm == std::vector<double>{450, 475, 500});
    CHECK(c.picking.floor_depth_mm == 0.0); // the floor is not known unless given
    CHECK(c.picking.shading);
    REQUIRE(parse("[picking]\nenabled = true\nmodels = [\"flange-shaft\", \"t-bar\", \"parts/plate.toml\"]\nfocal_px = 900\n"
                  "directed = false\ndepths_mm = [470, 490.5]\ntilt_steps = 3\nmax_candidates = 20\nmax_detections = 5\n"
                  "floor_depth_mm = 515\nshading = false\nnice = 0\n",
                  &c) == "");
    CHECK(c.picking.floor_depth_mm == 515.0);
    CHECK_FALSE(c.picking.shading);
    CHECK(c.picking.enabled);
    CHECK(c.picking.models == std::vector<std::string>{"flange-shaft", "t-bar", "parts/plate.toml"});
    CHECK(c.picking.focal_px == 900.0);
    CHECK_FALSE(c.picking.directed);
    CHECK(c.picking.depths_mm == std::vector<double>{470, 490.5});
    CHECK(c.picking.tilt_steps == 3);
    CHECK(c.picking.max_candidates == 20);
    CHECK(c.picking.max_detections == 5);
    CHECK(c.picking.nice == 0);
    // Models are checked even while picking is off, so a typo is found before it is switched on.
    CHECK(parse("[picking]\nmodels = [\"t-part\"]\n") ==
          "t.toml: picking.models: unknown model 't-part' (flange-shaft, l-bracket, t-bar, or a model file)");
    CHECK(parse("[picking]\nenabled = true\n").find("t.toml: picking.models: must name at least one model when "
                                                   "picking.enabled = true") == 0);
    CHECK(parse("[picking]\nenabled = true\nmodels = []\n").find("t.toml: picking.models: must name at least one") == 0);
    CHECK(parse("[picking]\nmodels = \"t-bar\"\n").find("t.toml: picking.models: must be an array") == 0);
    CHECK(parse("[picking]\nmodels = [3]\n") == "t.toml: picking.models: element 0 must be a model name or a model file");
    CHECK(parse("[picking]\nenabled = 1\n") == "t.toml: picking.enabled: must be true or false");
    CHECK(parse("[picking]\nfocal_px = -5\n").find("t.toml: picking.focal_px: must be in [0, 100000] (got -5)") == 0);
    CHECK(parse("[picking]\nfocal_px = nan\n").find("t.toml: picking.focal_px: must be in [0, 100000] (got nan)") == 0);
    CHECK(parse("[picking]\nfocal_px = 3\n").find("t.toml: picking.focal_px: must be 0 (the virtual rig's camera) or at least 10") == 0);
    CHECK(parse("[picking]\ndepths_mm = []\n") == "t.toml: picking.depths_mm: must be a non-empty array of depths in mm");
    CHECK(parse("[picking]\ndepths_mm = [450, 5]\n") == "t.toml: picking.depths_mm: element 1 must be a number in [50, 10000] mm (got 5)");
    CHECK(parse("[picking]\ndepths_mm = [\"far\"]\n") == "t.toml: picking.depths_mm: element 0 must be a number in [50, 10000] mm");
    CHECK(parse("[picking]\ntilt_steps = 0\n") == "t.toml: picking.tilt_steps: must be in 1..9 (got 0)");
    CHECK(parse("[picking]\nmax_candidates = 0\n") == "t.toml: picking.max_candidates: must be in 1..1000 (got 0)");
    CHECK(parse("[picking]\nfloor_depth_mm = 20\n").find("t.toml: picking.floor_depth_mm: must be 0 (not known) or at least 50 mm (got 20)") == 0);
    CHECK(parse("[picking]\nfloor_depth_mm = -1\n").find("t.toml: picking.floor_depth_mm: must be in [0, 10000]") == 0);
    CHECK(parse("[picking]\nnice = 20\n") == "t.toml: picking.nice: must be in 0..19 (got 20)");
    CHECK(parse("[picking]\nmodel = [\"t-bar\"]\n") == "t.toml: picking.model: unknown key");
    CHECK(parse("picking = true\n") == "t.toml: picking: must be a table");
}

TEST_CASE("picking config: model files load relative to the config file - rfcamd --check and the start refuse a bad one") {
    TempFolder f;
    const std::string rig = "[rig]\nfile = \"" RFCAM_SOURCE_DIR "/config/rig-8.toml\"\n[http]\nenabled = false\n[server]\nport = 0\n";
    f.write("plate.toml", "name = \"plate\"\n[[box]]\ncenter = [0, 0, 0]\nhalf = [30, 15, 4]\n");
    f.write("bad.toml", "name = \"bad\"\n[[box]]\ncenter = [0, 0, 0]\nhalf = [30, -15, 4]\n");
    DaemonConfig c;
    REQUIRE(load_daemon_config(f.write("ok.toml", rig + "[picking]\nenabled = true\nmodels = [\"t-bar\", \"plate.toml\"]\n"), c) == "");
    CHECK(check_startup(c) == "");
    REQUIRE(c.picking_models);
    REQUIRE(c.picking_models->size() == 2);
    CHECK((*c.picking_models)[0].name == "t-bar");
    CHECK((*c.picking_models)[1].name == "plate");
    // Off: the files are not read.
    REQUIRE(load_daemon_config(f.write("off.toml", rig + "[picking]\nmodels = [\"missing.toml\"]\n"), c) == "");
    CHECK(check_startup(c) == "");
    CHECK(!c.picking_models);
    for (const char* model : {"missing.toml", "bad.toml"}) {
        CAPTURE(std::string(model));
        const std::string path = f.write("bad-model.toml", rig + "[picking]\nenabled = true\nmodels = [\"" + model + "\"]\n");
        REQUIRE(load_daemon_config(path, c) == "");
        const std::string expect = path + ": picking.models: " + f.dir + "/" + model + ": ";
        CHECK(check_startup(c).find(expect) == 0);
        for (const char* mode : {" --check", ""}) {
            CAPTURE(std::string(mode));
            const Run r = run(std::string(RFCAMD_CMD) + " --config " + path + mode);
            CHECK(r.exit_code == 2);
            CHECK(r.output.find(expect) != std::string::npos);
            CHECK(std::count(r.output.begin(), r.output.end(), '\n') == 1);
        }
    }
    const Run unknown = run(std::string(RFCAMD_CMD) + " --config " +
                            f.write("unknown.toml", rig + "[picking]\nenabled = true\nmodels = [\"sprocket\"]\n") + " --check");
    CHECK(unknown.exit_code == 2);
    CHECK(unknown.output.find("unknown.toml: picking.models: unknown model 'sprocket' (flange-shaft, l-bracket, t-bar, or a model file)") !=
          std::string::npos);
}

TEST_CASE("POSES JSON: every value round-trips through nlohmann-json, the detections as rfcam pick writes them") {
    PoseResult r;
    r.frame.frame_id = 1234567890123ull;
    r.frame.m1_sequence = 41;
    r.frame.m2_sequence = 42;
    r.frame.m1_timestamp_ns = 5'000'000'001ull;
    r.frame.m2_timestamp_ns = 5'066'666'668ull;
    r.frame.published_ns = 5'080'000'000ull;
    r.frame.width = 320;
    r.frame.height = 240;
    r.finished_ns = 5'900'000'000ull;
    r.compute_ms = 812.25;
    r.stats.image_segments = 83;
    r.stats.ms_lines = 1.5, r.stats.ms_transform = 100.0, r.stats.ms_search = 200.25, r.stats.ms_refine = 500.0;
    r.directed = false;
    r.camera = pose::Intrinsics::for_size(320, 240);
    r.models = {"flange-shaft", "t-bar"};
    r.templates = 150;
    pose::Detection d;
    d.model = "t-bar";
    d.pose.R = pose::from_rpy_deg(10.0, -20.0, 135.0);
    d.pose.t = {12.5, -30.25, 470.0};
    d.x_mm = d.pose.t.x, d.y_mm = d.pose.t.y, d.z_mm = d.pose.t.z;
    d.roll_deg = 10.0, d.pitch_deg = -20.0, d.yaw_deg = 135.0;
    d.cost_px = 1.125, d.coverage = 0.875, d.score = 0.6;
    d.matched.push_back({1.0, 2.0, 30.5, 40.25, 90.0, true});
    r.detections = {d, d};
    r.detections[1].model = "flange-shaft\"\n"; // escaped, still one line
    const std::string text = poses_json(r);
    CHECK(text.find('\n') == std::string::npos);
    const json j = json::parse(text);
    CHECK(j["frame_id"] == 1234567890123ull);
    CHECK(j["m1_sequence"] == 41);
    CHECK(j["m2_sequence"] == 42);
    CHECK(j["timestamp_ns"] == 5'066'666'668ull); // the newer frame's exposure start
    CHECK(j["m1_timestamp_ns"] == 5'000'000'001ull);
    CHECK(j["m2_timestamp_ns"] == 5'066'666'668ull);
    CHECK(j["published_ns"] == 5'080'000'000ull);
    CHECK(j["finished_ns"] == 5'900'000'000ull);
    CHECK(j["compute_ms"].get<double>() == 812.25);
    CHECK(j["matching_ms"].get<double>() == doctest::Approx(801.75));
    CHECK(j["width"] == 320);
    CHECK(j["height"] == 240);
    CHECK(j["camera"]["focal_px"].get<double>() == r.camera.f);
    CHECK(j["camera"]["cx"].get<double>() == 159.5);
    CHECK(j["matching"] == "plain");
    CHECK(j["models"] == json::array({"flange-shaft", "t-bar"}));
    CHECK(j["templates"] == 150);
    CHECK(j["image_segments"] == 83);
    REQUIRE(j["detections"].size() == 2);
    const json& e = j["detections"][0];
    CHECK(e["model"] == "t-bar");
    CHECK(j["detections"][1]["model"] == "flange-shaft\"\n");
    CHECK(e["x_mm"].get<double>() == 12.5);
    CHECK(e["y_mm"].get<double>() == -30.25);
    CHECK(e["z_mm"].get<double>() == 470.0);
    CHECK(e["roll_deg"].get<double>() == 10.0);
    CHECK(e["pitch_deg"].get<double>() == -20.0);
    CHECK(e["yaw_deg"].get<double>() == 135.0);
    CHECK(e["score"].get<double>() == 0.6);
    CHECK(e["cost_px"].get<double>() == 1.125);
    CHECK(e["coverage"].get<double>() == 0.875);
    // The image position is the projection of the part origin.
    CHECK(e["u_px"].get<double>() == doctest::Approx(r.camera.cx + r.camera.f * 12.5 / 470.0));
    CHECK(e["v_px"].get<double>() == doctest::Approx(r.camera.cy - r.camera.f * 30.25 / 470.0));
    for (int i = 0; i < 3; ++i)
        for (int k = 0; k < 3; ++k) CHECK(e["rotation"][i][k].get<double>() == d.pose.R.m[i][k]);
    CHECK(e["matched_segments"] == json::parse("[[1.0, 2.0, 30.5, 40.25]]"));
    // The same keys as rfcam pick's poses.json (one writer for both).
    const json p = picking::detection_json<json>(d, r.camera);
    for (auto it = p.begin(); it != p.end(); ++it) CHECK(e.contains(it.key()));
    CHECK(e.size() == p.size());
}

TEST_CASE("GET_POSES on the request handler: the hook's answer, disabled without one, a payload is bad_payload") {
    ServerSettings settings;
    Health health;
    auto ask = [&](RequestHandler& h, const std::vector<std::uint8_t>& payload) {
        ClientState c;
        auto bytes = dtest::header_bytes(proto::kMagic, 1, proto::GET_POSES, 7, static_cast<std::uint32_t>(payload.size()));
        bytes.insert(bytes.end(), payload.begin(), payload.end());
        c.in = bytes;
        h.process(c, 1'000'000'000ull);
        REQUIRE(c.pending() >= proto::kHeaderBytes);
        const proto::Header hd = proto::get_header(c.out.data() + c.out_off);
        CHECK(hd.request_id == 7);
        CHECK_FALSE(c.closing); // the connection stays open either way
        return std::make_pair(hd, std::vector<std::uint8_t>(c.out.begin() + static_cast<long>(c.out_off) + 16, c.out.end()));
    };
    RequestHandler none(settings, health, {});
    auto [h0, p0] = ask(none, {});
    CHECK(h0.type == proto::ERROR);
    CHECK((p0[0] | (p0[1] << 8)) == proto::E_DISABLED);
    CHECK(proto::error_name(proto::E_DISABLED) == "disabled");

    RequestHandler with(settings, health, {});
    RequestHandler::PosesReply reply{proto::E_NOT_READY, "no poses yet"};
    with.set_poses([&] { return reply; });
    auto [h1, p1] = ask(with, {});
    CHECK(h1.type == proto::ERROR);
    CHECK((p1[0] | (p1[1] << 8)) == proto::E_NOT_READY);
    CHECK(std::string(p1.begin() + 4, p1.end()) == "no poses yet");
    reply = {0, "{\"detections\": []}"};
    auto [h2, p2] = ask(with, {});
    CHECK(h2.type == proto::POSES);
    CHECK(std::string(p2.begin(), p2.end()) == "{\"detections\": []}");
    auto [h3, p3] = ask(with, {1, 2});
    CHECK(h3.type == proto::ERROR);
    CHECK((p3[0] | (p3[1] << 8)) == proto::E_BAD_PAYLOAD);
}

TEST_CASE("rfcamd picking on the virtual rig's bin: not_ready, then poses of real parts - STATUS picking - rfcam get --poses - prompt stop") {
    // 320x240 keeps it to about a second per frame (docs/picking.md: about 20 s at 1024x768).
    auto d = dtest::start_daemon("[http]\nenabled = false\n[virtual_rig]\nscene = \"bin\"\nseed = 1\n"
                                 "[picking]\nenabled = true\nmodels = [\"flange-shaft\"]\n");
    proto::StreamClient client;
    REQUIRE(client.connect("127.0.0.1", d->port()) == "");
    int not_ready = 0;
    const auto t0 = std::chrono::steady_clock::now();
    const std::string text = wait_for_poses(client, kFirstPosesS, not_ready);
    const double first_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    REQUIRE_MESSAGE(!text.empty(), "no POSES within " << kFirstPosesS << " s");
    CHECK(not_ready >= 1); // asked right after the start: the first frame is still being matched
    const json j = json::parse(text);
    MESSAGE("first poses after " << first_s << " s: frame " << j["frame_id"] << ", " << j["detections"].size()
                                 << " detections, compute " << j["compute_ms"] << " ms");
    CHECK(j["frame_id"].get<std::uint64_t>() >= 1);
    CHECK(j["width"] == 320);
    CHECK(j["height"] == 240);
    CHECK(j["models"] == json::array({"flange-shaft"}));
    CHECK(j["templates"] == 75);
    CHECK(j["matching"] == "directed");
    CHECK(j["compute_ms"].get<double>() > 0.0);
    CHECK(j["timestamp_ns"].get<std::uint64_t>() > 0);
    CHECK(j["published_ns"].get<std::uint64_t>() >= j["timestamp_ns"].get<std::uint64_t>());
    CHECK(j["finished_ns"].get<std::uint64_t>() > j["published_ns"].get<std::uint64_t>());

    // Against the scene the rig renders: every detection is well formed, and
    // at least one is a part of the bin within 10 mm and 10 degrees.
    sim::SceneRequest req;
    req.name = "bin";
    req.seed = 1;
    req.width = 320, req.height = 240;
    req.size_given = true;
    sim::Scene scene;
    REQUIRE(sim::make_scene(req, scene) == "");
    const pose::PartModel& model = *pose::find_builtin_model("flange-shaft");
    const pose::Intrinsics cam = pose::Intrinsics::for_size(320, 240);
    REQUIRE(!j["detections"].empty());
    int near_truth = 0;
    for (const auto& e : j["detections"]) {
        CHECK(e["model"] == "flange-shaft");
        CHECK(e["score"].get<double>() > 0.0);
        CHECK(e["score"].get<double>() <= 1.0);
        CHECK(e["z_mm"].get<double>() > 300.0);
        CHECK(e["z_mm"].get<double>() < 700.0);
        for (const char* k : {"roll_deg", "pitch_deg", "yaw_deg"}) {
            CHECK(e[k].get<double>() >= -180.0);
            CHECK(e[k].get<double>() <= 180.0);
        }
        CHECK(e["u_px"].get<double>() >= 0.0);
        CHECK(e["u_px"].get<double>() < 320.0);
        CHECK(e["v_px"].get<double>() >= 0.0);
        CHECK(e["v_px"].get<double>() < 240.0);
        double u, v;
        cam.project({e["x_mm"].get<double>(), e["y_mm"].get<double>(), e["z_mm"].get<double>()}, u, v);
        CHECK(e["u_px"].get<double>() == doctest::Approx(u));
        CHECK(e["v_px"].get<double>() == doctest::Approx(v));
        const pose::V3 t{e["x_mm"].get<double>(), e["y_mm"].get<double>(), e["z_mm"].get<double>()};
        for (const auto& p : scene.parts) {
            pose::M3 truth;
            for (int i = 0; i < 9; ++i) truth.m[i / 3][i % 3] = p.rotation[static_cast<std::size_t>(i)];
            if (pose::norm(t - pose::V3{p.position_mm.x, p.position_mm.y, p.position_mm.z}) < 10.0 &&
                pose::rotation_error_deg(model, rows(e["rotation"]), truth) < 10.0) {
                ++near_truth;
                break;
            }
        }
    }
    CHECK(near_truth >= 1);

    // STATUS: the picking object, and frames kept flowing while it matched.
    std::string status;
    REQUIRE(client.request_json(proto::GET_STATUS, status) == "");
    json s = json::parse(status);
    REQUIRE(s.contains("picking"));
    CHECK(s["picking"]["enabled"] == true);
    CHECK(s["picking"]["results"].get<int>() >= 1);
    CHECK(s["picking"]["templates"] == 75);
    CHECK(s["picking"]["compute_ms"]["last"].get<double>() > 0.0);
    CHECK(s["picking"]["last_frame_id"].get<int>() >= 1);
#ifdef NDEBUG
    CHECK(s["picking"]["frames_skipped"].get<int>() >= 1); // 20 fps, about a second per match
    CHECK(s["frames_published"].get<double>() >= 10.0 * first_s); // the frame rate holds (20 fps asked)
#endif

    // The CLI reads the same result.
    const Run cli = run(std::string(RFCAM_BIN) + " get --poses --port " + std::to_string(d->port()));
    CHECK(cli.exit_code == 0);
    const json jc = json::parse(cli.output, nullptr, false);
    REQUIRE(jc.is_object());
    CHECK(jc["frame_id"].get<std::uint64_t>() >= j["frame_id"].get<std::uint64_t>());
    const std::string out = (std::filesystem::temp_directory_path() / ("rfcam-poses-" + std::to_string(::getpid()) + ".json")).string();
    const Run to_file = run(std::string(RFCAM_BIN) + " get --poses --port " + std::to_string(d->port()) + " --out " + out);
    CHECK(to_file.exit_code == 0);
    CHECK(to_file.output.find("poses of frame ") == 0);
    CHECK(json::parse(dtest::slurp(out), nullptr, false).contains("detections"));
    std::filesystem::remove(out);

    // Stop while a frame is being matched: the matcher is cancelled, the stop is prompt.
    const auto s0 = std::chrono::steady_clock::now();
    d->stop();
    const double stop_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - s0).count();
    MESSAGE("stop took " << stop_ms << " ms");
    CHECK(stop_ms < kStopMs);
}

TEST_CASE("rfcamd without picking: GET_POSES is ERROR disabled naming the config - STATUS picking.enabled false - rfcam get --poses says so") {
    auto d = dtest::start_daemon("[http]\nenabled = false\n");
    proto::StreamClient client;
    REQUIRE(client.connect("127.0.0.1", d->port()) == "");
    std::string text;
    std::uint16_t code = 0;
    const std::string e = client.request_json(proto::GET_POSES, text, 3000, &code);
    CHECK(code == proto::E_DISABLED);
    CHECK(e == "disabled: picking is disabled in test.toml: set [picking] enabled = true and models (docs/picking.md)");
    // The connection stays usable.
    std::string status;
    REQUIRE(client.request_json(proto::GET_STATUS, status) == "");
    const json s = json::parse(status);
    CHECK(s["picking"]["enabled"] == false);
    CHECK(s["picking"]["results"] == 0);
    CHECK(s["picking"]["frames_skipped"] == 0);
    const Run cli = run(std::string(RFCAM_BIN) + " get --poses --port " + std::to_string(d->port()));
    CHECK(cli.exit_code == 1);
    CHECK(cli.output == "rfcam get: the server does not run bin picking: disabled: picking is disabled in test.toml: set "
                        "[picking] enabled = true and models (docs/picking.md)\n");
    // Without --poses, --out is still needed.
    const Run no_out = run(std::string(RFCAM_BIN) + " get --port " + std::to_string(d->port()));
    CHECK(no_out.exit_code == 2);
    CHECK(no_out.output == "rfcam get: --out is required (or --poses)\n");
}
