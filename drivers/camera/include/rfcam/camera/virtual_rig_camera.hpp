// SPDX-License-Identifier: MIT
// Camera backend on the virtual rig: frames lit by what the firmware core actually lit, live.
//
// The rig owns a simulated LED controller (mcu/host SimMcu, the real firmware
// core) and steps it with the host clock on its own thread. The sensor is in
// external-trigger mode, like the IMX296: each trigger pulse the MCU emits is
// one exposure, and the frame is rendered from the on-time of every LED
// channel inside that pulse (SimMcu::lit_ticks_between). The camera never
// learns which pattern it saw; the daemon gets that from the MCU's reports,
// over open_mcu_port(), as it would from the real serial link.
//
// Faults, each counted in sensor frames (the sequence numbers):
// - drop: the sensor loses the frame (a sequence gap, as libcamera shows it);
// - wrong pattern: the MCU lights the other slot than its alternation says
//   (a select glitch; its report says what it lit);
// - jitter: the frame's SensorTimestamp is off by jitter_us;
// - MCU reset: the firmware core reboots before the frame.
// The rig records the truth of every frame: which pattern's light it holds.
#pragma once

#include "rfcam/camera/camera.hpp"
#include "rfcam/camera/sim_mcu_port.hpp"
#include "rfcam/rig/capture.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace rfcam::camera {

struct RigFaults {
    int drop_every = 0;          // > 0: drop sensor frames with sequence % drop_every == drop_every - 1
    int wrong_pattern_every = 0; // > 0: frames with sequence % n == n / 2 get the other slot
    int jitter_every = 0;        // > 0: frames with sequence % n == 1 get jitter_us added
    std::int64_t jitter_us = 0;
    std::vector<std::uint64_t> mcu_reset_at; // sensor sequences before which the MCU reboots
};

struct VirtualRigConfig {
    sim::SimConfig sim;          // scene (name, seed, size), ring, light, sensor
    RigFaults faults;
    std::string truth_log;       // when set: one line per sensor frame, "sequence truth delivered"
    int buffers = 4;
};

/// Which pattern a frame's light was (the rig's truth).
enum class TruthPattern : int { None = -1, M1 = 0, M2 = 1 };

struct FrameTruth {
    std::uint64_t sequence = 0;
    TruthPattern pattern = TruthPattern::None;
    bool delivered = false; // false: dropped by a fault or an overrun
};

class VirtualRigCamera final : public Camera {
public:
    /// Builds the scene and sets the renderer up (the slow part, ~1 s).
    /// Null plus `error` when the configuration is unusable.
    static std::unique_ptr<VirtualRigCamera> create(VirtualRigConfig config, std::string& error);
    ~VirtualRigCamera() override;
    VirtualRigCamera(const VirtualRigCamera&) = delete;
    VirtualRigCamera& operator=(const VirtualRigCamera&) = delete;

    /// The serial wire to the rig's MCU (call before start(); one link at a time).
    std::unique_ptr<mculink::Transport> open_mcu_port();
    /// The exposure the rig's auto exposure chose (us): what the MCU's trigger pulse should be.
    [[nodiscard]] std::int64_t auto_exposure_us() const;
    [[nodiscard]] int width() const;
    [[nodiscard]] int height() const;
    [[nodiscard]] const Rig& rig() const;
    /// The scene's ground truth (edges and labels), for tests and `rfcam eval`-like checks.
    [[nodiscard]] const sim::GroundTruth& ground_truth() const;
    /// Truth of the most recent sensor frames (up to 4096).
    [[nodiscard]] std::vector<FrameTruth> truth() const;
    /// Cuts the serial wire to the MCU (true) or mends it (false): while cut, bytes either
    /// way are lost, as with an unplugged cable (tests: a link error). The MCU keeps running.
    void cut_mcu_wire(bool cut);

    int start() override;
    void stop() override;
    int next_frame(CameraFrame& out, int timeout_ms) override;
    void release(const CameraFrame& frame) override;
    [[nodiscard]] std::string describe() const override;
    [[nodiscard]] CameraStats stats() const override;
    [[nodiscard]] const std::string& error() const override { return error_; }

    /// Classifies a frame's measured duties against M1 and M2 (exposed for tests).
    static TruthPattern classify(const std::vector<float>& duty, const std::vector<float>& m1,
                                 const std::vector<float>& m2);

private:
    struct Impl;
    explicit VirtualRigCamera(std::unique_ptr<Impl> impl);
    std::unique_ptr<Impl> impl_;
    std::string error_;
};

} // namespace rfcam::camera
