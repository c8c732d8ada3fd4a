// SPDX-License-Identifier: MIT
// rfcamd as a library: drivers from the configuration; capture, extraction and network threads.
#include "daemon.hpp"

#include "daemon_console.hpp"
#include "edge_frame.hpp"
#include "http_server.hpp"
#include "led_controller.hpp"
#include "log.hpp"
#include "pairing.hpp"
#include "pose_worker.hpp"
#include "rfcam/camera/clock.hpp"
#include "rfcam/camera/replay_camera.hpp"
#include "rfcam/camera/virtual_rig_camera.hpp"
#include "rfcam/pipeline/colour_matrix.hpp"
#include "rfcam/pipeline/average.hpp"
#include "rfcam/pipeline/fast.hpp"
#include "serial_console.hpp"
#include "json_text.hpp"
#include "stream_server.hpp"

#ifdef RFCAM_HAVE_LIBCAMERA
#include "rfcam/camera/libcamera_camera.hpp"
#endif
#include <pthread.h>
#include <rfcam/gpio/sim_gpio_chip.hpp>
#ifdef RFCAM_HAVE_GPIOD
#include <rfcam/gpio/gpiod_chip.hpp>
#endif
#include <serial_port.hpp>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <fstream>
#include <sys/stat.h>
#include <mutex>
#include <sstream>
#include <thread>

namespace rfcam::daemon {

namespace {

constexpr int kPoolFrames = 8;       // 2 held by the pairer, 2 pairs queued, 1 filling, slack
constexpr std::size_t kQueuedPairs = 2;
constexpr int kPublishedFrames = 6;  // newest + frames clients are still sending

void copy_rgb(const ColorView& v, ColorImage& out) {
    if (out.width != v.width || out.height != v.height) out = ColorImage(v.width, v.height);
    for (int y = 0; y < v.height; ++y) {
        const std::uint8_t* s = v.row(y);
        std::uint8_t* d = out.at(0, y);
        if (v.order == ChannelOrder::RGB) {
            std::memcpy(d, s, static_cast<std::size_t>(v.width) * 3);
        } else {
            for (int x = 0; x < v.width; ++x) d[3 * x] = s[3 * x + 2], d[3 * x + 1] = s[3 * x + 1], d[3 * x + 2] = s[3 * x];
        }
    }
}

} // namespace

struct Daemon::Impl {
    DaemonConfig config;
    Health health;
    std::string error;

    std::unique_ptr<camera::Camera> camera;
    camera::VirtualRigCamera* rig_camera = nullptr;
    camera::ReplayCamera* replay_camera = nullptr;
    std::unique_ptr<gpio::GpioChip> gpio;
    ReportBook book;
    std::unique_ptr<LedController> leds;
    std::unique_ptr<StreamServer> server;
    std::unique_ptr<HttpServer> http; // the live view and metrics (docs/http.md); null when off
    std::unique_ptr<PoseWorker> poses; // bin picking (docs/picking.md); null when [picking] is off
    std::unique_ptr<Extractor> extractor;
    // pipeline.average_pairs > 1: the extractor for one pair (one frame's noise curve), for the
    // pairs of a moving scene, published alone (docs/daemon.md, "Averaging pairs").
    std::unique_ptr<Extractor> single_extractor;
    std::string extractor_impl;
    ExtractorParams extractor_params; // as the extractor was made, but for the noise (make_two_shot() sets it)
    FastOptions extractor_options;
    // pipeline.estimate_noise with no curve configured: the noise curve is
    // estimated from a pair on its own thread (the extraction must not stall:
    // the capture would fill more pool slots meanwhile). The extraction
    // thread alone moves `state` (estimate_noise_step()); the worker hands
    // back its result under `mutex`.
    struct NoiseEstimation {
        enum class State {
            Off,     // a curve is configured, the estimate is done, or pipeline.estimate_noise is off
            Idle,    // to start on the next pair
            Running, // the worker has a pair
            Waiting, // the last try gave no curve: `wait` more pairs before the next
        };
        State state = State::Off;
        bool first = true; // no try has finished yet: pairs are skipped while it runs
        int wait = 0;
        std::thread worker;
        std::mutex mutex;
        bool finished = false;               // guarded by mutex: the worker is done
        std::unique_ptr<Extractor> result;   // guarded by mutex: its extractor (null: no curve)
        std::unique_ptr<Extractor> single;   // guarded by mutex: with average_pairs > 1, one pair's
        NoiseCurve curve;                    // guarded by mutex: the estimate (one pair's noise) with `result`
        std::atomic<bool> estimated{false};  // the extractor runs on a pair's own estimate (INFO)
    } noise_estimation;
    static constexpr int kNoiseRetryPairs = 30;
    // A calibration made through the console (`calibrate`) gives the extractor its noise curve
    // and ring chroma at once: the console thread makes the extractors (apply_calibration()),
    // the extraction thread takes them before its next pair (take_calibration()).
    struct CalibrationSwap {
        std::mutex mutex;
        std::unique_ptr<Extractor> ex, single; // guarded by mutex
        NoiseCurve curve;                      // guarded by mutex: empty when none was measured
        float ring_chroma = 1.0f;              // guarded by mutex
        std::atomic<bool> pending{false};
    } calibration_swap;
    std::string apply_calibration(const calib::CalibrationData& data);
    void take_calibration();
    // What INFO says of the extractor's noise curve and ring chroma (the start's, then a calibration's
    // once the extraction thread has taken it).
    std::atomic<int> noise_origin_now{static_cast<int>(DaemonConfig::NoiseOrigin::Default)};
    std::atomic<float> ring_chroma_now{1.0f};
    std::int64_t exposure_us = 0;

    // Frame pool: pixels copied out of the camera's buffer so it recycles at once.
    std::vector<ColorImage> pool;
    // The camera's own colour matrix, taken out of its frames (the capture thread's; the unmixer is
    // configured for reported_matrix whenever unmix_colour is on).
    ColourUnmixer unmixer;
    void take_frame(const camera::CameraFrame& f, ColorImage& out);
    // What INFO says of it: 0 the camera reports no matrix, 1 the identity, 2 its own taken out, 3 its own left in.
    std::atomic<int> colour_state{0};
    mutable std::mutex colour_mutex;                                  // INFO reads reported_matrix under it
    std::array<float, 9> reported_matrix{1, 0, 0, 0, 1, 0, 0, 0, 1}; // written by the capture thread alone
    std::vector<int> pool_refs;
    std::vector<std::uint64_t> pool_sequence;
    std::mutex pool_mutex;

    struct Job {
        Pair pair;
        std::uint64_t queued_ns = 0;
    };
    std::mutex job_mutex;
    std::condition_variable job_cv;
    std::deque<Job> jobs;

    // pipeline.average_pairs > 1 (extract thread only): the pairs so far,
    // their mean, and one frame's noise curve (the configured or estimated
    // one, before averaging) for PairAverage::moved().
    PairAverage average;
    ColorImage average_m1, average_m2;
    NoiseCurve frame_noise;
    std::uint64_t average_last_sequence = UINT64_MAX; // the newer frame of the last pair taken (none yet)
    std::atomic<bool> frame_noise_pooling_independent{true}; // frame_noise.pooling.independent(), for INFO

    std::vector<std::shared_ptr<EdgeFrame>> published;
    std::uint64_t next_frame_id = 1;

    std::thread capture_thread, extract_thread, tag_thread, gpio_thread, stall_thread;
    std::atomic<bool> stop{false};
    std::atomic<bool> capture_ok{true};
    std::atomic<bool> stalled{false}; // nothing published for health.stall_frames periods (docs/daemon.md, "Recovery")
    bool started = false;

    // The serial console (docs/daemon.md, "Serial console").
    std::atomic<std::uint64_t> hold_until_ns{0}; // frames with an earlier SensorTimestamp are not published
    std::mutex newest_mutex;
    std::shared_ptr<EdgeFrame> newest; // the newest published frame (its M1 for `capture`)
    std::string calibration_in_use = "none (the rig's ideal HSV duties)";
    std::unique_ptr<DaemonConsoleBackend> console_backend;

    // A calibration capture (docs/daemon.md, "calibrate"): while the stream is
    // held, the capture loop hands the first frame verified as lit after
    // `lit_after_ns` to the waiting calibration thread instead of dropping it.
    struct Grab {
        std::mutex mutex;
        std::condition_variable cv;
        std::uint64_t generation = 0; // one per request
        bool armed = false;
        bool done = false;
        std::uint64_t after_ns = 0;     // sensor timestamp at least (the LED tests' resume margin)
        std::uint64_t lit_after_ns = 0; // the MCU's flash report: exposure started at least
        ColorImage image;
        std::uint64_t sequence = 0;     // the taken frame's sensor sequence
        std::uint64_t rejected = 0;     // frames after `after_ns` that failed verification
    } grab;
    std::string grab_lit_after(std::uint64_t lit_after_ns, int timeout_ms, ColorImage& out, std::uint64_t& sequence);
    /// In the capture loop, for a held frame: true when the pending grab took it.
    bool offer_to_grab(const camera::CameraFrame& f, FrameTagger& tagger);
    std::unique_ptr<console::SerialConsole> console;

    int acquire_slot() {
        std::lock_guard lock(pool_mutex);
        for (int i = 0; i < kPoolFrames; ++i)
            if (pool_refs[static_cast<std::size_t>(i)] == 0) {
                pool_refs[static_cast<std::size_t>(i)] = 1;
                return i;
            }
        return -1;
    }
    void ref(int i) {
        std::lock_guard lock(pool_mutex);
        ++pool_refs[static_cast<std::size_t>(i)];
    }
    void unref(int i) {
        if (i < 0) return;
        std::lock_guard lock(pool_mutex);
        --pool_refs[static_cast<std::size_t>(i)];
    }

    int open_camera();
    int open_gpio();
    int load_calibration();
    int start_console();
    void capture_loop();
    void extract_loop();
    bool estimate_noise_step(const Pair& pair);
    void estimate_noise_from(int m1_buffer, int m2_buffer, Pair pair, ExtractorParams base);
    void replay_tag_loop();
    void stall_loop();
    /// Frame periods between published frames: 2 per pair averaged.
    [[nodiscard]] int publish_period_frames() const { return 2 * std::max(1, config.pipeline.average_pairs); }
    /// health.stall_frames frame periods, plus those a published frame takes beyond a pair's.
    [[nodiscard]] std::uint64_t stall_frames_ns() const {
        return static_cast<std::uint64_t>(std::max(0, config.health.stall_frames + publish_period_frames() - 2) * 1e9 /
                                          config.camera.fps);
    }
    [[nodiscard]] std::uint64_t stall_limit_ns() const {
        return config.health.stall_frames > 0 && leds ? stall_frames_ns() : 0;
    }
    /// The two-shot extractors for one frame's noise curve: `ex` for the frames extracted (the
    /// mean of pipeline.average_pairs pairs: the curve averaged) and, with average_pairs > 1,
    /// `single` for a moving scene's pairs, published alone. `ex` empty on failure (`err`).
    void make_two_shot(const NoiseCurve& curve, ExtractorParams params, const FastOptions& fo,
                       std::unique_ptr<Extractor>& ex, std::unique_ptr<Extractor>& single, std::string& err) const {
        single.reset();
        params.two_shot.noise = NoiseModel::fit(curve.averaged(config.pipeline.average_pairs));
        ex = make_fast_extractor(Method::TwoShot, config.rig.rig, params, fo, err);
        if (!ex || config.pipeline.average_pairs <= 1) return;
        params.two_shot.noise = NoiseModel::fit(curve);
        single = make_fast_extractor(Method::TwoShot, config.rig.rig, params, fo, err);
        if (!single) ex.reset();
    }
    std::string info_json() const;
    std::string status_json() const;
    int start_http();
};

Daemon::Daemon(DaemonConfig config) : impl_(std::make_unique<Impl>()) { impl_->config = std::move(config); }

Daemon::~Daemon() { stop(); }

int Daemon::Impl::open_camera() {
    const CameraSettings& cs = config.camera;
    if (cs.backend == "virtual-rig") {
        camera::VirtualRigConfig vc;
        vc.sim = sim::default_config(config.virtual_rig.scene, config.virtual_rig.seed, config.rig.rig.size());
        vc.sim.ring.rig = config.rig.rig;
        if (config.rig.radius_mm) vc.sim.ring.radius_mm = *config.rig.radius_mm;
        vc.sim.scene.width = cs.width;
        vc.sim.scene.height = cs.height;
        vc.sim.scene.size_given = true;
        vc.sim.sensor.noise = config.virtual_rig.noise;
        (void)sim::apply_isp_colour(config.virtual_rig.isp, vc.sim.sensor); // checked with the configuration
        vc.faults = config.virtual_rig.faults;
        vc.truth_log = config.virtual_rig.truth_log;
        vc.buffers = cs.buffers;
        std::string err;
        auto cam = camera::VirtualRigCamera::create(std::move(vc), err);
        if (!cam) {
            error = err;
            return -EINVAL;
        }
        exposure_us = cs.exposure_us > 0 ? cs.exposure_us : cam->auto_exposure_us();
        if (static_cast<double>(exposure_us) * config.camera.fps >= 0.9e6) {
            error = config.source + ": camera.fps: " + std::to_string(config.camera.fps) + " fps leaves no room for the " +
                    std::to_string(exposure_us) + " us exposure";
            return -EINVAL;
        }
        rig_camera = cam.get();
        camera = std::move(cam);
        return 0;
    }
    if (cs.backend == "replay") {
        std::string err;
        auto cam = camera::ReplayCamera::open(cs.replay_dir, err);
        if (!cam) {
            error = err;
            return -EINVAL;
        }
        replay_camera = cam.get();
        camera = std::move(cam);
        return 0;
    }
#ifdef RFCAM_HAVE_LIBCAMERA
    camera::StreamConfig sc;
    sc.camera_id = cs.id;
    sc.width = cs.width;
    sc.height = cs.height;
    sc.fps = cs.fps;
    sc.exposure_us = cs.exposure_us;
    sc.analogue_gain = static_cast<float>(cs.analogue_gain);
    sc.pixel_format = cs.pixel_format;
    sc.buffers = cs.buffers;
    exposure_us = cs.exposure_us;
    camera = std::make_unique<camera::LibcameraCamera>(sc);
    return 0;
#else
    error = "camera.backend: \"libcamera\" is not built in (libcamera-dev was missing at build time)";
    return -ENOTSUP;
#endif
}

int Daemon::Impl::open_gpio() {
    const GpioSettings& g = config.gpio;
    if (g.backend == "none") return 0;
    if (g.backend == "sim") {
        gpio = std::make_unique<gpio::SimGpioChip>();
    } else {
#ifdef RFCAM_HAVE_GPIOD
        auto chip = std::make_unique<gpio::GpiodChip>();
        if (int r = chip->open(g.chip); r < 0) {
            error = chip->error();
            return r;
        }
        gpio = std::move(chip);
#else
        error = "gpio.backend: \"gpiod\" is not built in (libgpiod-dev was missing at build time)";
        return -ENOTSUP;
#endif
    }
    if (g.pattern_select_line >= 0)
        if (int r = gpio->request_output(static_cast<unsigned>(g.pattern_select_line), false); r < 0) {
            error = gpio->error();
            return r;
        }
    if (g.strobe_line >= 0)
        if (int r = gpio->request_events(static_cast<unsigned>(g.strobe_line)); r < 0) {
            error = gpio->error();
            return r;
        }
    RFCAM_LOG(Gpio, Info) << gpio->describe() << ": pattern select line " << g.pattern_select_line << ", strobe line "
                          << g.strobe_line;
    return 0;
}

int Daemon::Impl::load_calibration() {
    const std::string& path = config.calibration.file;
    struct stat st{};
    if (path.empty() || !leds) return 0;
    if (::stat(path.c_str(), &st) != 0) {
        RFCAM_LOG(Console, Info) << "calibration.file " << path << " not there yet: ideal HSV duties until `calibrate`";
        return 0;
    }
    calib::CalibrationData data;
    calib::McuDutyTable table{};
    std::string err = calib::load_calibration_file(path, data);
    if (err.empty() && data.leds.size() != static_cast<std::size_t>(config.rig.rig.size()))
        err = path + ": " + std::to_string(data.leds.size()) + " LEDs, the rig has " + std::to_string(config.rig.rig.size());
    if (err.empty()) err = calib::mcu_duty_table(data, table);
    if (!err.empty()) {
        error = "calibration.file: " + err;
        return -EINVAL;
    }
    leds->set_initial_patterns(table[0], table[1]);
    calibration_in_use = data.created_utc + " (" + data.method + ", " + path + ")";
    RFCAM_LOG(Console, Info) << "calibration " << calibration_in_use << " loaded";
    return 0;
}

int Daemon::Impl::start_console() {
    if (config.console.device.empty()) return 0;
    std::string text;
    {
        std::ifstream in(config.source);
        std::stringstream ss;
        ss << in.rdbuf();
        text = ss.str();
    }
    ConsoleHooks hooks;
    hooks.config = &config;
    hooks.health = &health;
    hooks.leds = leds.get();
    hooks.camera_describe = [this] { return camera->describe(); };
    hooks.newest_m1 = [this](ColorImage& m1, std::uint64_t& id, std::uint64_t& seq) {
        std::shared_ptr<EdgeFrame> f;
        {
            std::lock_guard lock(newest_mutex);
            f = newest;
        }
        if (!f) return false;
        m1 = f->m1; // published frames are immutable, and not reused while referenced
        id = f->meta.frame_id;
        seq = f->meta.m1_sequence;
        return true;
    };
    hooks.hold_stream = [this] { hold_until_ns = UINT64_MAX; };
    hooks.resume_stream = [this] {
        // Frames exposed from now on are lit by the restored patterns; a frame
        // period and the timestamp offset of margin cover one already in flight.
        const auto margin_ns = static_cast<std::uint64_t>(1e9 / config.camera.fps) +
                               static_cast<std::uint64_t>(std::abs(config.pairing.timestamp_offset_us) * 1000);
        hold_until_ns = camera::boottime_ns() + margin_ns;
    };
    hooks.nominal_exposure_ms = static_cast<double>(exposure_us) / 1000.0;
    hooks.grab_lit_after = [this](std::uint64_t lit_after_ns, int timeout_ms, ColorImage& out, std::uint64_t& sequence) {
        return grab_lit_after(lit_after_ns, timeout_ms, out, sequence);
    };
    hooks.calibration_in_use = calibration_in_use;
    hooks.apply_calibration = [this](const calib::CalibrationData& data) { return apply_calibration(data); };
    console_backend = std::make_unique<DaemonConsoleBackend>(std::move(hooks), text);
    console::SerialConsole::Options o;
    o.path = config.console.device;
    o.baud = static_cast<int>(config.console.baud);
    o.session.echo = config.console.echo;
    console = std::make_unique<console::SerialConsole>(*console_backend, o);
    if (auto e = console->start(); !e.empty()) {
        error = "console.device: " + e;
        console.reset();
        console_backend.reset();
        return -ENODEV;
    }
    RFCAM_LOG(Console, Info) << "serial console on " << config.console.device;
    return 0;
}

int Daemon::start() {
    Impl& s = *impl_;
    if (s.started) return 0;
    s.health.started_ns = camera::boottime_ns();
    set_log_level(LogLevel::Info);
    LogLevel lvl;
    if (parse_log_level(s.config.log_level, lvl)) set_log_level(lvl);
    for (auto& [cat, level] : s.config.log_categories) {
        LogCategory c;
        if (parse_log_category(cat, c) && parse_log_level(level, lvl)) set_log_level(c, lvl);
    }

    // The extractor first: a configuration it refuses should fail before any device opens.
    // Its noise (docs/daemon.md, "Noise curve"): the calibration file's, else the rig file's, else the default sensor's.
    if (s.config.noise.empty())
        if (auto e = select_noise_curve(s.config); !e.empty()) {
            s.error = e;
            return -EINVAL;
        }
    ExtractorParams params = s.config.rig.params;
    const int k_avg = s.config.pipeline.average_pairs;
    s.frame_noise = s.config.noise;
    s.frame_noise_pooling_independent = s.config.noise.pooling.independent();
    s.average.reset();
    s.average_last_sequence = UINT64_MAX;
    if (k_avg > 1) {
        RFCAM_LOG(Pipeline, Info) << "averaging " << k_avg << " pairs a frame (pipeline.average_pairs): noise / "
                                  << std::sqrt(static_cast<double>(k_avg)) << ", 1/" << k_avg << " of the pair rate";
    }
    if (!s.config.noise_warning.empty())
        RFCAM_LOG(Pipeline, Warn) << "noise curve: " << s.config.noise_warning;
    else
        RFCAM_LOG(Pipeline, Info) << "noise curve: " << s.config.noise_source;
    params.two_shot_paper.hs_plane = HsPlane::Hexagon; // the fast path's plane (Equation 1)
    FastOptions fo;
    fo.threads = s.config.pipeline.threads;
    fo.confidence = s.config.pipeline.confidence;
    fo.isa = s.config.pipeline.isa;
    std::string err;
    // With pipeline.average_pairs the extractor sees the mean of K pairs, whose curve is the averaged one.
    s.make_two_shot(s.config.noise, params, fo, s.extractor, s.single_extractor, err);
    if (!s.extractor) {
        s.error = s.config.source + ": pipeline: " + err;
        return -EINVAL;
    }
    s.extractor_impl = s.extractor->implementation();
    s.extractor_params = params;
    s.noise_origin_now = static_cast<int>(s.config.noise_origin);
    s.ring_chroma_now = params.two_shot.ring_chroma;
    s.calibration_swap.pending = false;
    s.extractor_options = fo;
    {
        auto& ne = s.noise_estimation;
        const bool on = s.config.pipeline.estimate_noise && s.config.noise_is_default();
        ne.state = on ? Impl::NoiseEstimation::State::Idle : Impl::NoiseEstimation::State::Off;
        ne.first = true;
        ne.wait = 0;
        ne.finished = false;
        ne.estimated = false;
    }
    if (s.noise_estimation.state != Impl::NoiseEstimation::State::Off) {
        RFCAM_LOG(Pipeline, Info) << "noise curve: to be estimated from the first frame pair (pipeline.estimate_noise)";
    }

    if (int r = s.open_camera(); r < 0) return r;
    if (int r = s.open_gpio(); r < 0) return r;
    s.pool.resize(kPoolFrames);
    s.pool_refs.assign(kPoolFrames, 0);
    s.pool_sequence.assign(kPoolFrames, 0);
    s.published.clear();
    for (int i = 0; i < kPublishedFrames; ++i) s.published.push_back(std::make_shared<EdgeFrame>());

    s.server = std::make_unique<StreamServer>(
        s.config.server, s.health, [&s] { return s.info_json(); }, [&s] { return s.status_json(); });
    // Bin picking: a pose worker thread on the newest frame; GET_POSES copies its newest result.
    s.poses.reset();
    if (s.config.picking.enabled) {
        if (!s.config.picking_models)
            if (auto e = load_picking_models(s.config); !e.empty()) {
                s.error = e;
                return -EINVAL;
            }
        s.poses = std::make_unique<PoseWorker>(s.config.picking, *s.config.picking_models, s.config.rig.rig,
                                               s.config.rig.radius_mm.value_or(30.0), [&s] {
                                                   std::lock_guard lock(s.newest_mutex);
                                                   return s.newest;
                                               });
    }
    s.server->set_poses([&s]() -> RequestHandler::PosesReply {
        if (!s.poses)
            return {proto::E_DISABLED, "picking is disabled in " + s.config.source +
                                           ": set [picking] enabled = true and models (docs/picking.md)"};
        return s.poses->answer();
    });
    // GET_FRAME answers not_ready rather than an old frame when nothing was
    // published for 10 frame periods (at least 2 s): capture stalled or held;
    // before the first frame it waits up to the stall limit (at least that).
    const auto stale_ns = std::max<std::uint64_t>(
        2'000'000'000u, static_cast<std::uint64_t>((8.0 + s.publish_period_frames()) * 1e9 / s.config.camera.fps));
    const std::uint64_t stall_ns = s.stall_frames_ns();
    s.server->set_stale_limit_ns(stale_ns, std::max(stale_ns, stall_ns));
    // Woken only once the TCP subscribers have the frame (on the network thread;
    // http is made below, before the first frame is published).
    s.server->set_after_fanout([&s](const std::shared_ptr<EdgeFrame>& f) {
        if (s.http) s.http->publish(f);
        if (s.poses) s.poses->notify();
    });
    if (int r = s.server->start(); r < 0) {
        s.error = s.server->error();
        return r;
    }
    if (int r = s.start_http(); r < 0) {
        s.server->stop();
        return r;
    }
    if (int r = s.camera->start(); r < 0) {
        s.error = s.camera->error();
        if (s.http) s.http->stop();
        s.server->stop();
        return r;
    }
    RFCAM_LOG(Camera, Info) << s.camera->describe();

    // The LED controller after the camera: its first trigger pulse finds the sensor running.
    std::unique_ptr<mculink::Transport> transport;
    if (s.config.led.link == "virtual") {
        transport = s.rig_camera->open_mcu_port();
    } else if (s.config.led.link == "serial") {
        auto port = std::make_unique<mculink::SerialPort>();
        if (int r = port->open(s.config.led.device, s.config.led.baud); r < 0) {
            s.error = "led.device: " + port->error();
            s.camera->stop();
            s.server->stop();
            return r;
        }
        transport = std::move(port);
    }
    if (transport) {
        s.leds = std::make_unique<LedController>(std::move(transport), s.config.led, s.config.rig.rig, s.book, s.health);
        if (int r = s.load_calibration(); r < 0) {
            s.leds.reset();
            s.camera->stop();
            s.server->stop();
            return r;
        }
        const auto exposure = static_cast<std::uint32_t>(s.exposure_us);
        if (int r = s.leds->start(s.config.camera.fps, exposure, s.gpio.get(), s.config.gpio.pattern_select_line); r < 0) {
            s.error = s.leds->error();
            s.leds.reset();
            s.camera->stop();
            s.server->stop();
            return r;
        }
    }
    s.stop = false;
    s.capture_ok = true;
    s.capture_thread = std::thread([&s] { s.capture_loop(); });
    s.extract_thread = std::thread([&s] { s.extract_loop(); });
    if (s.poses) s.poses->start();
    if (s.replay_camera) s.tag_thread = std::thread([&s] { s.replay_tag_loop(); });
    s.stalled = false;
    s.stall_thread = std::thread([&s] { s.stall_loop(); });
    if (s.gpio && s.config.gpio.strobe_line >= 0)
        s.gpio_thread = std::thread([&s] {
            gpio::GpioEvent ev;
            while (!s.stop)
                if (s.gpio->wait_event(ev, 100) > 0) ++s.health.strobe_events;
        });
    s.started = true;
    // Last: the console reads every part above. A configured console that
    // does not open is a startup error, like any other device.
    if (int r = s.start_console(); r < 0) {
        const std::string e = s.error;
        stop();
        s.error = e;
        return r;
    }
    RFCAM_LOG(Daemon, Info) << "running: " << s.config.camera.width << "x" << s.config.camera.height << " at "
                            << s.config.camera.fps << " fps, extractor " << s.extractor_impl << ", port "
                            << s.server->port();
    return 0;
}

void Daemon::stop() {
    Impl& s = *impl_;
    if (!s.started) return;
    if (s.console) s.console->stop(); // cancels a calibration before the LEDs go
    s.console.reset();
    s.console_backend.reset();
    s.stop = true;
    s.job_cv.notify_all();
    if (s.leds) s.leds->stop(); // LEDs off first: nothing lit while the rest winds down
    if (s.poses) s.poses->stop(); // cancels the frame being matched
    s.capture_thread.join();
    s.extract_thread.join();
    if (s.noise_estimation.worker.joinable()) s.noise_estimation.worker.join();
    {
        std::lock_guard lock(s.noise_estimation.mutex);
        s.noise_estimation.result.reset();
        s.noise_estimation.finished = false;
    }
    if (s.tag_thread.joinable()) s.tag_thread.join();
    if (s.gpio_thread.joinable()) s.gpio_thread.join();
    if (s.stall_thread.joinable()) s.stall_thread.join();
    s.camera->stop();
    if (s.http) s.http->stop();
    s.server->stop();
    {
        std::lock_guard lock(s.newest_mutex);
        s.newest.reset();
    }
    s.started = false;
    RFCAM_LOG(Daemon, Info) << "stopped";
}

void Daemon::Impl::stall_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-stall"); // for top -H, perf and gdb
    // Counts running time with nothing published: a turn later than kMaxTurn
    // (the daemon was stopped or starved) adds kMaxTurn only, so SIGSTOP time
    // is not held against the pipeline; a held stream (LED test, calibration)
    // is not a stall.
    constexpr std::uint64_t kTurn = 100'000'000ull, kMaxTurn = 250'000'000ull;
    const std::uint64_t limit = stall_limit_ns();
    std::uint64_t last = camera::boottime_ns(), seen = health.frames_published, live = 0;
    while (!stop) {
        std::this_thread::sleep_for(std::chrono::nanoseconds(kTurn));
        const std::uint64_t now = camera::boottime_ns();
        const std::uint64_t dt = std::min(now - last, kMaxTurn);
        last = now;
        const std::uint64_t count = health.frames_published;
        if (count != seen || hold_until_ns.load() > now) {
            seen = count;
            live = 0;
        } else {
            live += dt;
        }
        health.stall_ns = live;
        const bool was = stalled;
        stalled = limit && live > limit;
        if (stalled && !was) {
            RFCAM_LOG(Health, Error) << "nothing published for " << live / 1'000'000 << " ms of running time ("
                                     << config.health.stall_frames << " frame periods) despite "
                                     << health.mcu_recoveries_total() << " MCU recoveries and "
                                     << health.mcu_recovery_failures << " failed attempts (mcu fault "
                                     << mcu_fault_name(health.mcu_fault) << "): unhealthy";
        }
    }
}

void Daemon::Impl::replay_tag_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-tag"); // for top -H, perf and gdb
    // The replay's manifest stands in for the MCU's reports.
    camera::ReplayTag t;
    while (!stop)
        if (replay_camera->next_tag(t, 100)) {
            FlashReport r;
            r.frame_counter = t.frame_counter;
            r.slot = t.slot;
            r.exposure_start_ns = t.exposure_start_ns;
            book.add(r);
            ++health.mcu_reports;
        }
}

void Daemon::Impl::take_frame(const camera::CameraFrame& f, ColorImage& out) {
    // A camera that did not take the identity matrix (docs/daemon.md, "The camera's colour processing")
    // reports its own in each frame's metadata: the frame goes to the pipeline with it taken out.
    // Within 1e-3 it is the same matrix (an ISP may report it rounded differently from frame to frame).
    auto differs = [](const std::array<float, 9>& a, const std::array<float, 9>& b) {
        for (std::size_t i = 0; i < 9; ++i)
            if (std::fabs(a[i] - b[i]) > 1e-3f) return true;
        return false;
    };
    if (f.has_colour_matrix && differs(f.colour_matrix, reported_matrix)) {
        if (config.camera.unmix_colour) {
            CameraColour colour;
            for (std::size_t i = 0; i < 9; ++i) colour.ccm[i / 3][i % 3] = f.colour_matrix[i];
            (void)parse_output_tone(config.camera.tone, colour.tone); // validated with the configuration
            colour.gamma = config.camera.gamma;
            std::ostringstream m;
            for (std::size_t i = 0; i < 9; ++i) m << (i ? (i % 3 ? ", " : "; ") : "[") << f.colour_matrix[i];
            m << "]";
            if (auto err = unmixer.configure(colour); !err.empty()) {
                RFCAM_LOG(Camera, Warn) << "the camera's colour matrix " << m.str() << " cannot be taken out (" << err
                                        << "); frames go to the pipeline as they are";
                unmixer.configure(CameraColour{});
            } else if (unmixer.active()) {
                RFCAM_LOG(Camera, Info) << "the camera applies the colour matrix " << m.str()
                                        << "; taking it out of every frame (tone curve " << config.camera.tone << ")";
            } else {
                RFCAM_LOG(Camera, Info) << "the camera's colour matrix is the identity";
            }
        }
        std::lock_guard lock(colour_mutex);
        reported_matrix = f.colour_matrix;
    }
    static constexpr std::array<float, 9> kIdentity{1, 0, 0, 0, 1, 0, 0, 0, 1};
    const int state = !f.has_colour_matrix                             ? 0
                      : !differs(f.colour_matrix, kIdentity)           ? 1
                      : config.camera.unmix_colour && unmixer.active() ? 2
                                                                       : 3;
    if (state != colour_state.load(std::memory_order_relaxed)) {
        std::lock_guard lock(colour_mutex);
        colour_state.store(state);
    }
    if (state == 2) unmixer.apply(f.image, out);
    else copy_rgb(f.image, out);
}

void Daemon::Impl::capture_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-capture");
    const std::int64_t period_ns = static_cast<std::int64_t>(1e9 / config.camera.fps);
    FrameTagger tagger(config.pairing.tolerance_us * 1000, config.pairing.timestamp_offset_us * 1000);
    SlidingPairer pairer(static_cast<std::uint64_t>(config.pairing.max_gap_frames * static_cast<double>(period_ns)));
    bool have_sequence = false;
    std::uint64_t last_sequence = 0;
    int consecutive_errors = 0;
    while (!stop) {
        camera::CameraFrame f;
        const int r = camera->next_frame(f, 100);
        if (r == 0) continue;
        if (r < 0) {
            if (++consecutive_errors > 50) {
                RFCAM_LOG(Camera, Error) << "camera keeps failing (" << r << "): " << camera->error();
                capture_ok = false;
                break;
            }
            continue;
        }
        consecutive_errors = 0;
        ++health.frames_captured;
        if (have_sequence && f.sequence > last_sequence + 1)
            health.dropped[static_cast<std::size_t>(DropReason::SensorGap)] += f.sequence - last_sequence - 1;
        have_sequence = true;
        last_sequence = f.sequence;
        // An LED test or a pattern upload: this frame's light may not be the
        // pattern its report names, so it must not be paired.
        if (f.sensor_timestamp_ns < hold_until_ns.load()) {
            if (!offer_to_grab(f, tagger)) health.count_drop(DropReason::Held);
            camera->release(f);
            continue;
        }

        // Its report may still be on the wire: wait (bounded) for one at least as new.
        book.wait_after(f.sensor_timestamp_ns - static_cast<std::uint64_t>(config.pairing.timestamp_offset_us * 1000) -
                            static_cast<std::uint64_t>(config.pairing.tolerance_us * 1000),
                        config.pairing.report_wait_ms);
        const TagResult tag = tagger.tag(f.sequence, f.sensor_timestamp_ns, book);
        if (!tag.ok) {
            health.count_drop(tag.reason);
            RFCAM_LOG(Pairing, Debug) << "frame " << f.sequence << " dropped: " << drop_reason_name(tag.reason);
            camera->release(f);
            continue;
        }
        const int slot = acquire_slot();
        if (slot < 0) {
            health.count_drop(DropReason::Overrun);
            camera->release(f);
            continue;
        }
        take_frame(f, pool[static_cast<std::size_t>(slot)]);
        pool_sequence[static_cast<std::size_t>(slot)] = f.sequence;
        camera->release(f);
        ++health.frames_tagged;

        TaggedFrame tf;
        tf.buffer = slot;
        tf.sequence = f.sequence;
        tf.timestamp_ns = f.sensor_timestamp_ns;
        tf.report = tag.report;
        int evicted = -1;
        const std::uint64_t stale_before = pairer.stale, repeats_before = pairer.repeats;
        auto pair = pairer.add(tf, evicted); // the pairer now holds `slot`'s first reference
        unref(evicted);
        health.pairs_stale += pairer.stale - stale_before;
        health.pattern_repeats += pairer.repeats - repeats_before;
        if (!pair) continue;
        ++health.pairs;
        ref(pair->m1.buffer);
        ref(pair->m2.buffer);
        Job dropped_job;
        bool dropped = false;
        {
            std::lock_guard lock(job_mutex);
            if (jobs.size() >= kQueuedPairs) {
                dropped_job = jobs.front();
                jobs.pop_front();
                dropped = true;
            }
            jobs.push_back({*pair, camera::boottime_ns()});
        }
        job_cv.notify_one();
        if (dropped) {
            ++health.pairs_skipped_busy;
            unref(dropped_job.pair.m1.buffer);
            unref(dropped_job.pair.m2.buffer);
        }
    }
    for (int b : pairer.held()) unref(b);
}

std::string Daemon::Impl::grab_lit_after(std::uint64_t lit_after_ns, int timeout_ms, ColorImage& out,
                                         std::uint64_t& sequence) {
    // The same margin as the end of an LED test (resume_stream): a frame
    // period and the timestamp offset after the upload, so a frame already in
    // flight, lit (partly) by the previous duties, is never taken.
    const auto margin_ns = static_cast<std::uint64_t>(1e9 / config.camera.fps) +
                           static_cast<std::uint64_t>(std::abs(config.pairing.timestamp_offset_us) * 1000);
    std::unique_lock lock(grab.mutex);
    ++grab.generation;
    grab.armed = true;
    grab.done = false;
    grab.after_ns = lit_after_ns + margin_ns;
    grab.lit_after_ns = lit_after_ns;
    grab.rejected = 0;
    const bool got = grab.cv.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return grab.done || stop.load(); });
    grab.armed = false;
    if (!got || !grab.done) {
        if (stop) return "the daemon is stopping";
        return "no frame verified as lit by the calibration duties within " + std::to_string(timeout_ms) +
               " ms of the upload (" + std::to_string(grab.rejected) +
               " failed the flash-report check; 'health' shows the drop reasons): camera stalled or MCU reports missing";
    }
    std::swap(out, grab.image);
    sequence = grab.sequence;
    return {};
}

bool Daemon::Impl::offer_to_grab(const camera::CameraFrame& f, FrameTagger& tagger) {
    std::uint64_t generation = 0, lit_after_ns = 0;
    {
        std::lock_guard lock(grab.mutex);
        if (!grab.armed || grab.done || f.sensor_timestamp_ns < grab.after_ns) return false;
        generation = grab.generation;
        lit_after_ns = grab.lit_after_ns;
    }
    // The stream's own verification: exactly one flash report at this frame's
    // SensorTimestamp, lit in full, the MCU counter in step with the sensor
    // sequence; and that flash started after the upload.
    book.wait_after(f.sensor_timestamp_ns - static_cast<std::uint64_t>(config.pairing.timestamp_offset_us * 1000) -
                        static_cast<std::uint64_t>(config.pairing.tolerance_us * 1000),
                    config.pairing.report_wait_ms);
    const TagResult tag = tagger.tag(f.sequence, f.sensor_timestamp_ns, book);
    std::lock_guard lock(grab.mutex);
    if (!grab.armed || grab.done || grab.generation != generation) return false;
    if (!tag.ok || tag.report.exposure_start_ns < lit_after_ns) {
        ++grab.rejected;
        if (!tag.ok) health.count_drop(tag.reason);
        else health.count_drop(DropReason::Held);
        RFCAM_LOG(Pairing, Debug) << "calibration: frame " << f.sequence << " not taken ("
                                  << (tag.ok ? "flash started before the upload" : drop_reason_name(tag.reason)) << ")";
        return true; // counted
    }
    take_frame(f, grab.image);
    grab.sequence = f.sequence;
    grab.done = true;
    health.count_drop(DropReason::Held); // not published: the stream is held
    grab.cv.notify_all();
    return true;
}

/// No noise curve configured: the first pair's own estimate replaces the
/// default sensor's (docs/daemon.md, "Noise curve"); the extractor is made
/// again with it, once. On the extraction thread, for every pair while the
/// estimation is on: takes a finished try's extractor (Off from then on), or
/// after a try that gave none (too dark, clipped) waits kNoiseRetryPairs pairs,
/// or starts a try on this pair (its buffers held until the worker is done).
/// Returns true when the pair is to be skipped: the first try still runs, and
/// the first edges published are to use its curve.
bool Daemon::Impl::estimate_noise_step(const Pair& pair) {
    using State = NoiseEstimation::State;
    NoiseEstimation& ne = noise_estimation;
    if (ne.state == State::Running) {
        std::unique_ptr<Extractor> ex, single;
        NoiseCurve curve;
        {
            std::lock_guard lock(ne.mutex);
            if (!ne.finished) return ne.first;
            ne.finished = false;
            ex = std::move(ne.result);
            single = std::move(ne.single);
            curve = std::move(ne.curve);
        }
        ne.first = false;
        if (ex) {
            extractor = std::move(ex);
            if (single) single_extractor = std::move(single);
            frame_noise = std::move(curve);
            frame_noise_pooling_independent = frame_noise.pooling.independent();
            ne.estimated = true;
            ne.state = State::Off;
            return false;
        }
        ne.state = State::Waiting; // the default sensor's until a later pair gives one
        ne.wait = kNoiseRetryPairs;
    }
    if (ne.state == State::Waiting) {
        if (--ne.wait > 0) return false;
        ne.state = State::Idle;
        return false; // this pair is the 30th the retry waits; the next one is tried
    }
    if (ne.state != State::Idle) return false;
    if (ne.worker.joinable()) ne.worker.join();
    ref(pair.m1.buffer);
    ref(pair.m2.buffer);
    ne.state = State::Running;
    ne.worker = std::thread(&Impl::estimate_noise_from, this, pair.m1.buffer, pair.m2.buffer, pair, extractor_params);
    return ne.first;
}

void Daemon::Impl::estimate_noise_from(int m1_buffer, int m2_buffer, Pair pair, ExtractorParams params) {
    pthread_setname_np(pthread_self(), "rfcamd-noise");
    std::string why;
    const NoiseCurve est = estimate_noise_curve(pool[static_cast<std::size_t>(m1_buffer)].view(),
                                                pool[static_cast<std::size_t>(m2_buffer)].view(), why);
    unref(m1_buffer);
    unref(m2_buffer);
    std::unique_ptr<Extractor> ex, single;
    if (est.empty()) {
        RFCAM_LOG(Pipeline, Warn) << "noise curve: not estimated from frames " << pair.m1.sequence << "/"
                                  << pair.m2.sequence << " (" << why << "); the default sensor's until a later pair";
    } else {
        // One pair's noise; the extractor sees the mean of average_pairs pairs.
        std::string err;
        make_two_shot(est, params, extractor_options, ex, single, err);
        if (!ex) {
            RFCAM_LOG(Pipeline, Error) << "noise curve: the estimate was refused (" << err
                                       << "); the default sensor's stays, tried again " << kNoiseRetryPairs
                                       << " pairs later";
        } else {
            float lo = 1e9f, hi = 0.0f;
            for (const auto& ch : est.sigma)
                for (float v : ch) lo = std::min(lo, v), hi = std::max(hi, v);
            char b[160];
            std::snprintf(b, sizeof b, "sigma %.2f..%.2f codes", static_cast<double>(lo), static_cast<double>(hi));
            RFCAM_LOG(Pipeline, Info) << "noise curve: estimated from frames " << pair.m1.sequence << "/"
                                      << pair.m2.sequence << " (" << b << "), in place of the default sensor's";
        }
    }
    std::lock_guard lock(noise_estimation.mutex);
    noise_estimation.result = std::move(ex);
    noise_estimation.single = std::move(single);
    noise_estimation.curve = est;
    noise_estimation.finished = true;
}

/// On the console's thread, after `calibrate` uploaded its patterns: the
/// extractors for the calibration's noise curve and ring chroma, handed to the
/// extraction thread for its next pair. A calibration without a noise curve
/// (no level was usable) gives the ring chroma alone: the curve in use stays.
/// Returns what the reply says of it.
std::string Daemon::Impl::apply_calibration(const calib::CalibrationData& data) {
    NoiseChoice n = noise_from_calibration(config, data);
    const bool measured = n.origin == DaemonConfig::NoiseOrigin::Calibration;
    std::unique_ptr<Extractor> ex, single;
    if (measured) {
        ExtractorParams params;
        {
            std::lock_guard lock(calibration_swap.mutex); // the extraction thread writes extractor_params under it
            params = extractor_params;
        }
        params.two_shot.ring_chroma = n.ring_chroma;
        std::string err;
        make_two_shot(n.noise, params, extractor_options, ex, single, err);
        if (!ex) {
            RFCAM_LOG(Pipeline, Error) << "noise curve: the calibration's was refused (" << err
                                       << "); the extractor keeps the one it has";
            return "the extractor keeps its noise curve and ring chroma (the calibration's were refused: " + err + ")";
        }
    }
    {
        std::lock_guard lock(calibration_swap.mutex);
        calibration_swap.ex = std::move(ex);
        calibration_swap.single = std::move(single);
        calibration_swap.curve = measured ? n.noise : NoiseCurve{};
        calibration_swap.ring_chroma = n.ring_chroma;
        calibration_swap.pending.store(true, std::memory_order_release);
    }
    char b[48];
    std::snprintf(b, sizeof b, "ring chroma %.3f", static_cast<double>(n.ring_chroma));
    if (!measured) {
        RFCAM_LOG(Pipeline, Warn) << "calibrate: no noise curve measured; the extractor keeps its own, with the "
                                  << b << " from the next pair";
        return std::string("the extractor's ") + b + " from the next pair (no noise curve measured: it keeps its own)";
    }
    RFCAM_LOG(Pipeline, Info) << "noise curve: " << n.source << ", " << b << ": the extractor's from the next pair";
    return "the extractor's noise curve (measured, " + describe_curve(n.noise) + ") and " + b + " from the next pair";
}

/// On the extraction thread: the calibration's extractors in place of the ones in use (a noise
/// estimate to come or running is not taken any more: the calibration's curve is measured), or,
/// with no curve measured, the ones in use made again with the calibration's ring chroma.
void Daemon::Impl::take_calibration() {
    std::unique_ptr<Extractor> ex, single;
    NoiseCurve curve;
    float chroma = 1.0f;
    {
        std::lock_guard lock(calibration_swap.mutex);
        if (!calibration_swap.pending.load(std::memory_order_relaxed)) return;
        calibration_swap.pending = false;
        ex = std::move(calibration_swap.ex);
        single = std::move(calibration_swap.single);
        curve = std::move(calibration_swap.curve);
        chroma = calibration_swap.ring_chroma;
        extractor_params.two_shot.ring_chroma = chroma; // a later noise estimate's extractor keeps it
    }
    if (!ex) {
        std::string err;
        make_two_shot(frame_noise, extractor_params, extractor_options, ex, single, err);
        if (!ex) {
            RFCAM_LOG(Pipeline, Error) << "calibrate: the ring chroma was refused (" << err << ")";
            return;
        }
    } else {
        frame_noise = std::move(curve);
        frame_noise_pooling_independent = frame_noise.pooling.independent();
        noise_estimation.state = NoiseEstimation::State::Off;
        noise_estimation.estimated = false;
        noise_origin_now = static_cast<int>(DaemonConfig::NoiseOrigin::Calibration); // made only for a measured curve
    }
    extractor = std::move(ex);
    single_extractor = std::move(single);
    ring_chroma_now = chroma;
}

void Daemon::Impl::extract_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-extract");
    EdgeMap edges;
    while (!stop) {
        Job job;
        {
            std::unique_lock lock(job_mutex);
            if (!job_cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return !jobs.empty() || stop; })) continue;
            if (stop) break;
            job = jobs.front();
            jobs.pop_front();
        }
        const ColorImage* m1 = &pool[static_cast<std::size_t>(job.pair.m1.buffer)];
        const ColorImage* m2 = &pool[static_cast<std::size_t>(job.pair.m2.buffer)];
        if (calibration_swap.pending.load(std::memory_order_acquire)) take_calibration();
        if (noise_estimation.state != NoiseEstimation::State::Off && estimate_noise_step(job.pair)) {
            // The first edges published wait for the first estimate (a few pairs; the extraction
            // never stalls): pairs meanwhile are skipped as when the extraction is busy.
            unref(job.pair.m1.buffer);
            unref(job.pair.m2.buffer);
            ++health.pairs_skipped_busy;
            continue;
        }
        Extractor* ex = extractor.get();
        if (config.pipeline.average_pairs > 1) {
            // Pairs overlap (each frame pairs with the one before and the one after): the means take
            // every other one, so that each frame's noise is in one mean, once.
            const std::uint64_t lo = std::min(job.pair.m1.sequence, job.pair.m2.sequence),
                                hi = std::max(job.pair.m1.sequence, job.pair.m2.sequence);
            if (lo <= average_last_sequence && average_last_sequence <= hi) {
                unref(job.pair.m1.buffer);
                unref(job.pair.m2.buffer);
                continue;
            }
            average_last_sequence = hi; // a camera restarted from 0 shares no frame with it
            // A moved scene begins the mean anew, and its pair is published alone (with one pair's
            // noise): a scene that keeps moving is served at the pair rate, as without averaging.
            double share = 0.0;
            const bool moved = average.moved(m1->view(), frame_noise, &share);
            if (moved) {
                RFCAM_LOG(Pipeline, Debug) << "average: frames " << job.pair.m1.sequence << "/" << job.pair.m2.sequence
                                           << " differ from the mean of " << average.count() << " at "
                                           << 100.0 * share << "% of the pixels: begun again";
                average.reset();
                ++health.average_restarts;
            }
            if (average.width() != m1->width || average.height() != m1->height) average.reset(); // another frame size
            if (auto aerr = average.add(m1->view(), m2->view()); !aerr.empty()) {
                RFCAM_LOG(Pipeline, Error) << aerr;
                unref(job.pair.m1.buffer);
                unref(job.pair.m2.buffer);
                continue;
            }
            ++health.pairs_averaged;
            if (moved) {
                ex = single_extractor.get();
            } else {
                unref(job.pair.m1.buffer); // the mean holds it now
                unref(job.pair.m2.buffer);
                job.pair.m1.buffer = job.pair.m2.buffer = -1;
                if (average.count() < config.pipeline.average_pairs) continue;
                average.mean(average_m1, average_m2);
                average.reset();
                m1 = &average_m1;
                m2 = &average_m2;
            }
        }
        Frames frames;
        frames.m1 = m1->view();
        frames.m2 = m2->view();
        const std::uint64_t t0 = camera::boottime_ns();
        const std::string err = ex->extract(frames, edges);
        const std::uint64_t t1 = camera::boottime_ns();
        if (!err.empty()) {
            RFCAM_LOG(Pipeline, Error) << "extraction failed: " << err;
            unref(job.pair.m1.buffer);
            unref(job.pair.m2.buffer);
            continue;
        }
        const std::uint64_t us = (t1 - t0) / 1000;
        health.extraction_us_last = us;
        health.extraction_us_total += us;
        if (us > health.extraction_us_max) health.extraction_us_max = us;

        // A frame no client still holds (use_count 1: only this pool).
        std::shared_ptr<EdgeFrame> out;
        for (auto& p : published)
            if (p.use_count() == 1) {
                out = p;
                break;
            }
        if (!out) {
            out = std::make_shared<EdgeFrame>(); // every slot in use by slow senders: grow once
            published.push_back(out);
        }
        out->reset_encodings();
        out->labels = edges.labels;
        if (config.pipeline.confidence) out->confidence = edges.confidence;
        out->m1.width = m1->width;
        out->m1.height = m1->height;
        out->m1.pixels = m1->pixels;
        proto::FrameMeta& m = out->meta;
        m.frame_id = next_frame_id++;
        m.m1_sequence = job.pair.m1.sequence;
        m.m2_sequence = job.pair.m2.sequence;
        m.m1_mcu_counter = job.pair.m1.report.frame_counter;
        m.m2_mcu_counter = job.pair.m2.report.frame_counter;
        m.m1_timestamp_ns = job.pair.m1.timestamp_ns;
        m.m2_timestamp_ns = job.pair.m2.timestamp_ns;
        m.newest = job.pair.newest_is_m2 ? 1 : 0;
        m.n_leds = static_cast<std::uint8_t>(config.rig.rig.size());
        m.width = static_cast<std::uint16_t>(edges.labels.width());
        m.height = static_cast<std::uint16_t>(edges.labels.height());
        m.extraction_us = static_cast<std::uint32_t>(us);
        m.dropped_frames = health.dropped_total();
        m.published_ns = camera::boottime_ns();
        unref(job.pair.m1.buffer);
        unref(job.pair.m2.buffer);
        {
            std::lock_guard lock(newest_mutex);
            newest = out;
        }
        server->publish(out); // the HTTP view and the pose worker get it after the TCP fan-out
        health.last_published_ns = m.published_ns;
        ++health.frames_published;
    }
    std::lock_guard lock(job_mutex);
    for (auto& j : jobs) unref(j.pair.m1.buffer), unref(j.pair.m2.buffer);
    jobs.clear();
}

std::string Daemon::Impl::info_json() const {
    nlohmann::ordered_json ring = nlohmann::ordered_json::array();
    for (const Led& l : config.rig.rig.leds) ring.push_back({{"angle_deg", l.angle_deg}, {"hue_deg", l.hue_deg}});
    const nlohmann::ordered_json j = {
        {"protocol", 1},
        {"daemon_version", RFCAM_VERSION},
        {"width", config.camera.width},
        {"height", config.camera.height},
        {"fps", config.camera.fps},
        {"camera", camera ? camera->describe() : ""},
        {"extractor", extractor_impl},
        {"mcu", leds ? leds->identity() : ""},
        {"rig", {{"name", config.rig.name}, {"radius_mm", config.rig.radius_mm.value_or(0.0)}, {"leds", ring}}},
        {"labels", "0 none, k = LED k-1, the LED on the shadow side of the edge"},
        // Where the two-shot extractor's noise curve comes from (docs/daemon.md, "Noise curve").
        {"noise_curve", noise_origin_now == static_cast<int>(DaemonConfig::NoiseOrigin::Calibration) ? "calibration"
                        : noise_origin_now == static_cast<int>(DaemonConfig::NoiseOrigin::Rig)       ? "rig"
                        : noise_estimation.estimated                                  ? "estimated"
                        : config.pipeline.estimate_noise                              ? "estimating"
                                                                                      : "default"},
        {"average_pairs", config.pipeline.average_pairs}, // pipeline.average_pairs (docs/daemon.md, "Averaging pairs")
        // Whether the curve in use carries pooling ratios other than 1 (a demosaicing camera's
        // noise, correlated between neighbours: docs/pipeline.md, "The other estimates' noise").
        {"noise_correlated", !frame_noise_pooling_independent.load()},
        // The ring's chroma as the camera sees it, which scales the thresholds (docs/pipeline.md).
        {"ring_chroma", ring_chroma_now.load()},
    };
    // The colour matrix the camera reports applying (docs/daemon.md, "The camera's colour processing").
    nlohmann::ordered_json out = j;
    {
        std::lock_guard lock(colour_mutex);
        const int state = colour_state.load();
        out["colour_matrix"] = state == 0 ? "none reported" : state == 1 ? "identity" : state == 2 ? "taken out" : "left in";
        out["colour_matrix_values"] = state == 0 ? nlohmann::ordered_json(nullptr) : nlohmann::ordered_json(reported_matrix);
    }
    return json_text(out);
}

std::string Daemon::Impl::status_json() const {
    using json = nlohmann::ordered_json;
    const Health& h = health;
    const std::uint64_t now = camera::boottime_ns();
    const std::uint64_t pub = h.frames_published;
    const std::uint64_t last_pub = h.last_published_ns;
    json dropped = json::object();
    for (int i = 0; i < static_cast<int>(DropReason::Count); ++i)
        dropped[std::string(drop_reason_name(static_cast<DropReason>(i)))] = h.dropped[static_cast<std::size_t>(i)].load();
    json by_cause = json::object();
    for (int i = 0; i < static_cast<int>(RecoveryCause::Count); ++i)
        by_cause[recovery_cause_name(static_cast<RecoveryCause>(i))] = h.mcu_recoveries[static_cast<std::size_t>(i)].load();
    const camera::CameraStats cs = camera ? camera->stats() : camera::CameraStats{};
    const json j = {
        {"uptime_s", static_cast<double>(now - h.started_ns) / 1e9},
        {"healthy", capture_ok && !stalled},
        {"last_frame_age_ms", last_pub ? json((now > last_pub ? now - last_pub : 0) / 1'000'000) : json(nullptr)},
        {"stall_ms", h.stall_ns / 1'000'000},
        {"stall_limit_ms", stall_limit_ns() / 1'000'000},
        {"frames_captured", h.frames_captured.load()},
        {"frames_tagged", h.frames_tagged.load()},
        {"dropped_total", h.dropped_total()},
        {"dropped", dropped},
        {"pairs", h.pairs.load()},
        {"pairs_stale", h.pairs_stale.load()},
        {"pattern_repeats", h.pattern_repeats.load()},
        {"pairs_skipped_busy", h.pairs_skipped_busy.load()},
        {"frames_published", pub},
        {"extraction_ms",
         {{"last", static_cast<double>(h.extraction_us_last) / 1000.0},
          {"mean", pub ? static_cast<double>(h.extraction_us_total) / 1000.0 / static_cast<double>(pub) : 0.0},
          {"max", static_cast<double>(h.extraction_us_max) / 1000.0}}},
        {"camera", {{"frames", cs.frames_completed}, {"failed", cs.frames_failed}, {"overruns", cs.overruns}}},
        {"clients",
         {{"connected", h.clients_connected.load()},
          {"total", h.clients_total.load()},
          {"rejected", h.clients_rejected.load()},
          {"closed_slow", h.clients_closed_slow.load()},
          {"closed_idle", h.clients_closed_idle.load()},
          {"request_errors", h.request_errors.load()},
          {"frames_sent", h.frames_sent.load()},
          {"frames_skipped", h.frames_skipped_clients.load()}}},
        {"mcu",
         {{"link", leds ? (h.mcu_state == 1 ? "up" : h.mcu_state == 2 ? "reconnecting" : "down") : "none"},
          {"fault", leds ? mcu_fault_name(h.mcu_fault) : "none"},
          {"armed", leds && h.mcu_armed},
          {"recoveries", h.mcu_recoveries_total()},
          {"recoveries_by_cause", by_cause},
          {"recovery_failures", h.mcu_recovery_failures.load()},
          {"reports", h.mcu_reports.load()},
          {"resets", h.mcu_resets.load()},
          {"events_lost", h.mcu_events_lost.load()},
          {"frames_unreported", leds ? leds->frames_unreported() : 0}}},
        {"gpio", {{"strobe_events", h.strobe_events.load()}}},
        {"picking", poses ? poses->status() : PoseWorker::status_disabled()},
        {"pairs_averaged", h.pairs_averaged.load()},
        {"average_restarts", h.average_restarts.load()},
    };
    return json_text(j);
}

int Daemon::Impl::start_http() {
    if (!config.http.enabled) return 0;
    HttpServer::Hooks hooks;
    hooks.info = [this] { return info_json(); };
    hooks.status = [this] { return status_json(); };
    hooks.gauges = [this] {
        DaemonGauges g;
        g.healthy = capture_ok && !stalled;
        g.uptime_s = static_cast<double>(camera::boottime_ns() - health.started_ns) / 1e9;
        g.have_leds = leds != nullptr;
        g.frames_unreported = leds ? leds->frames_unreported() : 0;
        const camera::CameraStats cs = camera ? camera->stats() : camera::CameraStats{};
        g.camera_frames = cs.frames_completed;
        g.camera_failed = cs.frames_failed;
        g.camera_overruns = cs.overruns;
        return g;
    };
    http = std::make_unique<HttpServer>(config.http, config.rig.rig, health, std::move(hooks));
    if (int r = http->start(); r < 0) {
        // Without an [http] table the live view is a convenience on its default
        // port: a port in use (another daemon, another service) leaves it off.
        // Configured explicitly, it is a start failure like the TCP port.
        if (!config.http.configured) {
            RFCAM_LOG(Server, Warn) << http->error() << ": live view off (set [http] port, or enabled = false)";
            http.reset();
            return 0;
        }
        error = http->error();
        http.reset();
        return r;
    }
    return 0;
}

bool Daemon::healthy() const { return impl_->capture_ok && !impl_->stalled; }
int Daemon::http_port() const { return impl_->http ? impl_->http->port() : 0; }
const std::string& Daemon::error() const { return impl_->error; }
int Daemon::port() const { return impl_->server ? impl_->server->port() : 0; }
const Health& Daemon::health() const { return impl_->health; }
std::string Daemon::status_json() const { return impl_->status_json(); }
camera::VirtualRigCamera* Daemon::virtual_rig() const { return impl_->rig_camera; }

void Daemon::log_health() const {
    const Health& h = impl_->health;
    RFCAM_LOG(Health, Info) << "captured " << h.frames_captured << ", dropped " << h.dropped_total() << ", pairs "
                            << h.pairs << ", published " << h.frames_published << ", extraction last "
                            << h.extraction_us_last << " us, clients " << h.clients_connected << ", mcu "
                            << (h.mcu_state == 1 ? "up" : "down") << " (fault " << mcu_fault_name(h.mcu_fault)
                            << ", recoveries " << h.mcu_recoveries_total() << ")";
}

} // namespace rfcam::daemon
