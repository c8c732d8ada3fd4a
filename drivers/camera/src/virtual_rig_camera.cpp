// SPDX-License-Identifier: MIT
// Camera backend on the virtual rig: the firmware core steps with the host clock, the sensor renders each trigger pulse.
#include "rfcam/camera/virtual_rig_camera.hpp"

#include "rfcam/camera/clock.hpp"
#include "rfcam/rig/ground_truth.hpp"
#include "rfcam/rig/patterns.hpp"
#include "rfcam/rig/renderer.hpp"

#include <host/rfc_sim.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

namespace rfcam::camera {

namespace {

constexpr std::uint32_t kMcuTickHz = 1'000'000; // 1 tick = 1 us: MCU ticks map to host ns exactly
constexpr std::size_t kTruthKept = 4096;

// One exposure as the trigger line framed it, waiting for the sensor thread.
struct Exposure {
    std::uint64_t sequence = 0;
    std::uint64_t start_ticks = 0, end_ticks = 0;
    std::array<std::uint64_t, RFC_CHANNELS> lit{};
    bool drop = false;
};

std::uint64_t mix64(std::uint64_t x) {
    x ^= x >> 33;
    x *= 0xff51afd7ed558ccdull;
    x ^= x >> 33;
    x *= 0xc4ceb9fe1a85ec53ull;
    x ^= x >> 33;
    return x;
}

} // namespace

struct VirtualRigCamera::Impl {
    VirtualRigConfig config;
    sim::Scene scene;
    sim::RingModel ring;
    sim::VirtualRig renderer;
    sim::GroundTruth truth_map;
    std::vector<float> m1, m2;

    std::shared_ptr<SimMcuWire> wire = std::make_shared<SimMcuWire>();
    mcu::SimMcu mcu{kMcuTickHz, "virtual-rig"};
    std::uint64_t t0_ns = 0; // host time of MCU tick 0

    std::thread mcu_thread, sensor_thread;
    std::atomic<bool> stop{false};
    std::atomic<bool> wire_cut{false}; // cut_mcu_wire()
    bool running = false;

    // MCU thread -> sensor thread.
    std::mutex exposure_mutex;
    std::condition_variable exposure_cv;
    std::deque<Exposure> exposures;

    // Sensor thread -> next_frame().
    std::vector<ColorImage> buffers;
    std::vector<bool> buffer_busy;
    std::mutex frame_mutex;
    std::condition_variable frame_cv;
    std::deque<CameraFrame> ready;
    CameraStats stats;
    std::atomic<std::uint64_t> exposure_overruns{0}; // counted on the MCU thread
    std::deque<FrameTruth> truth;
    std::FILE* truth_file = nullptr;

    bool faulty(int every, std::uint64_t seq, std::uint64_t phase) const {
        return every > 0 && seq % static_cast<std::uint64_t>(every) == phase;
    }

    void mcu_loop();
    void sensor_loop();
};

std::unique_ptr<VirtualRigCamera> VirtualRigCamera::create(VirtualRigConfig config, std::string& error) {
    auto impl = std::make_unique<Impl>();
    impl->config = std::move(config);
    Impl& s = *impl;
    if (s.config.buffers < 2 || s.config.buffers > 32) {
        error = "virtual rig: buffers must be 2..32";
        return nullptr;
    }
    if (auto e = sim::make_scene(s.config.sim.scene, s.scene); !e.empty()) {
        error = "virtual rig: " + e;
        return nullptr;
    }
    s.ring = s.config.sim.ring;
    if (s.config.sim.led_spread > 0.0) s.ring.randomize_response(s.config.sim.led_spread, s.config.sim.scene.seed);
    if (s.ring.rig.size() * 3 > static_cast<int>(RFC_CHANNELS)) {
        error = "virtual rig: " + std::to_string(s.ring.rig.size()) + " LEDs need more than the MCU's " +
                std::to_string(RFC_CHANNELS) + " channels";
        return nullptr;
    }
    if (auto e = s.renderer.setup(s.scene, s.ring, s.config.sim.light, s.config.sim.sensor); !e.empty()) {
        error = "virtual rig: " + e;
        return nullptr;
    }
    if (auto e = sim::compute_ground_truth(s.scene, s.ring, s.truth_map); !e.empty()) {
        error = "virtual rig: " + e;
        return nullptr;
    }
    s.m1 = sim::duty_m1(s.ring.rig);
    s.m2 = sim::duty_m2(s.ring.rig);
    s.buffers.resize(static_cast<std::size_t>(s.config.buffers));
    for (auto& b : s.buffers) b = ColorImage(s.scene.width(), s.scene.height());
    s.buffer_busy.assign(s.buffers.size(), false);
    return std::unique_ptr<VirtualRigCamera>(new VirtualRigCamera(std::move(impl)));
}

VirtualRigCamera::VirtualRigCamera(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

VirtualRigCamera::~VirtualRigCamera() {
    stop();
    {
        std::lock_guard lock(impl_->wire->mutex);
        impl_->wire->closed = true;
    }
    impl_->wire->to_host_cv.notify_all();
}

std::unique_ptr<mculink::Transport> VirtualRigCamera::open_mcu_port() {
    return std::make_unique<SimMcuPort>(impl_->wire);
}

std::int64_t VirtualRigCamera::auto_exposure_us() const {
    return static_cast<std::int64_t>(std::llround(impl_->renderer.exposure_ms() * 1000.0));
}
int VirtualRigCamera::width() const { return impl_->scene.width(); }
int VirtualRigCamera::height() const { return impl_->scene.height(); }
const Rig& VirtualRigCamera::rig() const { return impl_->ring.rig; }
const sim::GroundTruth& VirtualRigCamera::ground_truth() const { return impl_->truth_map; }

std::vector<FrameTruth> VirtualRigCamera::truth() const {
    std::lock_guard lock(impl_->frame_mutex);
    return {impl_->truth.begin(), impl_->truth.end()};
}

void VirtualRigCamera::cut_mcu_wire(bool cut) { impl_->wire_cut = cut; }

TruthPattern VirtualRigCamera::classify(const std::vector<float>& duty, const std::vector<float>& m1,
                                        const std::vector<float>& m2) {
    // Largest per-channel difference: a frame is a pattern's only when every
    // channel carried that pattern's light (within PWM quantization).
    auto distance = [&](const std::vector<float>& p) {
        float worst = 0.0f;
        for (std::size_t c = 0; c < duty.size() && c < p.size(); ++c) worst = std::max(worst, std::fabs(duty[c] - p[c]));
        return worst;
    };
    constexpr float kTolerance = 0.02f;
    if (duty.size() != m1.size()) return TruthPattern::None;
    if (distance(m1) <= kTolerance) return TruthPattern::M1;
    if (distance(m2) <= kTolerance) return TruthPattern::M2;
    return TruthPattern::None;
}

int VirtualRigCamera::start() {
    Impl& s = *impl_;
    if (s.running) return 0;
    if (!s.config.truth_log.empty()) {
        s.truth_file = std::fopen(s.config.truth_log.c_str(), "w");
        if (!s.truth_file) {
            error_ = "virtual rig: cannot write truth log " + s.config.truth_log;
            return -errno;
        }
    }
    s.stop = false;
    s.t0_ns = boottime_ns() - s.mcu.now_ticks() * 1000u;
    s.mcu_thread = std::thread([&s] { s.mcu_loop(); });
    s.sensor_thread = std::thread([&s] { s.sensor_loop(); });
    s.running = true;
    return 0;
}

void VirtualRigCamera::stop() {
    Impl& s = *impl_;
    if (!s.running) return;
    s.stop = true;
    s.wire->to_mcu_cv.notify_all();
    s.exposure_cv.notify_all();
    s.mcu_thread.join();
    s.sensor_thread.join();
    s.running = false;
    if (s.truth_file) std::fclose(s.truth_file);
    s.truth_file = nullptr;
    s.frame_cv.notify_all();
}

void VirtualRigCamera::Impl::mcu_loop() {
    std::vector<std::uint8_t> in;
    std::size_t scanned = 0;
    bool trigger = false;
    std::uint64_t start_ticks = 0;
    std::uint64_t sequence = 0;
    while (!stop) {
        {
            std::unique_lock lock(wire->mutex);
            // Wake at least every millisecond: the MCU's frame grid is in step with the host clock.
            wire->to_mcu_cv.wait_for(lock, std::chrono::milliseconds(1), [&] { return !wire->to_mcu.empty() || stop; });
            in.swap(wire->to_mcu);
        }
        const std::uint64_t target = (boottime_ns() - t0_ns) / 1000u;
        while (mcu.now_ticks() < target) {
            // Small steps, so a fault meant for the next frame lands before it starts.
            mcu.advance_to(std::min(target, mcu.now_ticks() + 500u));
            const auto& log = mcu.log();
            for (; scanned < log.size(); ++scanned) {
                const mcu::OutputChange& ch = log[scanned];
                if (ch.trigger && !trigger) {
                    start_ticks = ch.at_ticks;
                } else if (!ch.trigger && trigger) {
                    Exposure e;
                    e.sequence = sequence++;
                    e.start_ticks = start_ticks;
                    e.end_ticks = ch.at_ticks;
                    e.lit = mcu.lit_ticks_between(start_ticks, ch.at_ticks);
                    e.drop = faulty(config.faults.drop_every, e.sequence,
                                    static_cast<std::uint64_t>(config.faults.drop_every - 1));
                    {
                        std::lock_guard lock(exposure_mutex);
                        // One exposure may wait while the previous one renders (reads out): a sensor
                        // holds no more, and a deeper queue would only add latency.
                        if (exposures.empty()) exposures.push_back(e);
                        else ++exposure_overruns; // the sensor is behind: this exposure is lost
                    }
                    exposure_cv.notify_one();
                    // Faults aimed at the next frame, before it starts.
                    const std::uint64_t next = sequence;
                    const int wp = config.faults.wrong_pattern_every;
                    if (faulty(wp, next, static_cast<std::uint64_t>(wp / 2))) mcu.core().alt_next ^= 1u;
                    const auto& resets = config.faults.mcu_reset_at;
                    if (std::find(resets.begin(), resets.end(), next) != resets.end()) mcu.reset();
                }
                trigger = ch.trigger;
            }
            if (!trigger && mcu.lit_mask() == 0 && scanned == log.size() && !log.empty()) {
                mcu.clear_log();
                scanned = 0;
            }
        }
        if (wire_cut) in.clear(); // an unplugged cable: the host's bytes are lost
        // Bytes from the host arrive now, after the clock caught up: replies carry the current time.
        if (!in.empty()) {
            mcu.host_write(in);
            in.clear();
        }
        std::vector<std::uint8_t> out = mcu.host_read();
        if (wire_cut) out.clear(); // and the MCU's
        if (!out.empty()) {
            {
                std::lock_guard lock(wire->mutex);
                if (wire->to_host.size() + out.size() <= SimMcuWire::kMaxBuffered)
                    wire->to_host.insert(wire->to_host.end(), out.begin(), out.end());
            }
            wire->to_host_cv.notify_all();
        }
    }
}

void VirtualRigCamera::Impl::sensor_loop() {
    std::vector<float> duty(m1.size());
    while (!stop) {
        Exposure e;
        {
            std::unique_lock lock(exposure_mutex);
            if (!exposure_cv.wait_for(lock, std::chrono::milliseconds(50), [&] { return !exposures.empty() || stop; }))
                continue;
            if (stop) break;
            e = exposures.front();
            exposures.pop_front();
        }
        const double exposure_ticks = static_cast<double>(e.end_ticks - e.start_ticks);
        for (std::size_t c = 0; c < duty.size(); ++c)
            duty[c] = exposure_ticks > 0 ? static_cast<float>(static_cast<double>(e.lit[c]) / exposure_ticks) : 0.0f;
        // The rig's patterns are in units of the flash window; the frame's
        // duties are in units of the exposure. Compare shapes: scale by the peak.
        std::vector<float> shape = duty;
        const float peak = *std::max_element(shape.begin(), shape.end());
        if (peak > 0.0f)
            for (float& v : shape) v /= peak;
        const TruthPattern pattern = classify(shape, m1, m2);

        int index = -1;
        if (!e.drop) {
            std::lock_guard lock(frame_mutex);
            for (std::size_t i = 0; i < buffer_busy.size(); ++i)
                if (!buffer_busy[i]) {
                    index = static_cast<int>(i);
                    buffer_busy[i] = true;
                    break;
                }
            if (index < 0) ++stats.overruns;
        }
        if (index >= 0) {
            sim::FrameRequest request;
            request.duty = duty;
            request.exposure_ms = exposure_ticks / 1000.0;
            request.flash_ms = request.exposure_ms;
            request.noise_seed = mix64(config.sim.scene.seed * 0x9E3779B97F4A7C15ull + e.sequence);
            ColorImage& image = buffers[static_cast<std::size_t>(index)];
            if (!renderer.render(request, image).empty()) {
                std::lock_guard lock(frame_mutex);
                buffer_busy[static_cast<std::size_t>(index)] = false;
                ++stats.frames_failed;
                index = -1;
            }
        }
        std::int64_t jitter_ns = 0;
        if (faulty(config.faults.jitter_every, e.sequence, 1)) jitter_ns = config.faults.jitter_us * 1000;
        {
            std::lock_guard lock(frame_mutex);
            truth.push_back({e.sequence, pattern, index >= 0});
            if (truth.size() > kTruthKept) truth.pop_front();
            if (index >= 0) {
                CameraFrame f;
                f.image = buffers[static_cast<std::size_t>(index)].view();
                f.sequence = e.sequence;
                f.sensor_timestamp_ns = static_cast<std::uint64_t>(
                    static_cast<std::int64_t>(t0_ns + e.start_ticks * 1000u) + jitter_ns);
                f.completed_ns = boottime_ns();
                f.buffer = index;
                // A sensor with colour processing reports the matrix its ISP applied, as libcamera's metadata does.
                if (const sim::SensorModel& sm = config.sim.sensor; !sm.plain_colour()) {
                    f.has_colour_matrix = true;
                    for (std::size_t i = 0; i < 9; ++i) f.colour_matrix[i] = static_cast<float>(sm.ccm[i / 3][i % 3]);
                }
                ready.push_back(f);
                ++stats.frames_completed;
            }
        }
        if (truth_file) {
            std::fprintf(truth_file, "%llu %s %d\n", static_cast<unsigned long long>(e.sequence),
                         pattern == TruthPattern::M1 ? "M1" : pattern == TruthPattern::M2 ? "M2" : "none",
                         index >= 0 ? 1 : 0);
            std::fflush(truth_file);
        }
        if (index >= 0) frame_cv.notify_one();
    }
}

int VirtualRigCamera::next_frame(CameraFrame& out, int timeout_ms) {
    Impl& s = *impl_;
    std::unique_lock lock(s.frame_mutex);
    if (!s.frame_cv.wait_for(lock, std::chrono::milliseconds(std::max(0, timeout_ms)),
                             [&] { return !s.ready.empty() || !s.running; }))
        return 0;
    if (s.ready.empty()) return s.running ? 0 : -ENODEV;
    out = s.ready.front();
    s.ready.pop_front();
    return 1;
}

void VirtualRigCamera::release(const CameraFrame& frame) {
    Impl& s = *impl_;
    std::lock_guard lock(s.frame_mutex);
    if (frame.buffer >= 0 && static_cast<std::size_t>(frame.buffer) < s.buffer_busy.size())
        s.buffer_busy[static_cast<std::size_t>(frame.buffer)] = false;
}

std::string VirtualRigCamera::describe() const {
    return "virtual rig, scene " + impl_->config.sim.scene.name + " " + std::to_string(width()) + "x" +
           std::to_string(height()) + ", " + std::to_string(impl_->ring.rig.size()) + " LEDs";
}

CameraStats VirtualRigCamera::stats() const {
    std::lock_guard lock(impl_->frame_mutex);
    CameraStats st = impl_->stats;
    st.overruns += impl_->exposure_overruns.load();
    return st;
}

} // namespace rfcam::camera
