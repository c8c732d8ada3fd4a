// SPDX-License-Identifier: MIT
// rfcamd's ConsoleBackend: the serial console's view of the running daemon (status, config, LED tests, capture, calibration).
//
// Every call comes from the console thread or the calibration thread and
// touches the capture path only through lock-free counters, the newest
// published frame (a shared_ptr copy) and the stream hold (an atomic the
// capture loop reads): nothing here makes capture or streaming wait. MCU
// commands go through LedController, which hands its link over between turns
// of its loop. docs/daemon.md ("Serial console") says what each command does
// on the virtual rig and on the appliance.
#pragma once

#include "config.hpp"
#include "console_backend.hpp"
#include "health.hpp"
#include "led_controller.hpp"

#include <toml++/toml.h>

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>

namespace rfcam::daemon {

/// What the backend reads from and asks of the daemon.
struct ConsoleHooks {
    const DaemonConfig* config = nullptr;
    Health* health = nullptr;
    LedController* leds = nullptr;           // null: led.link = "none" / "replay"
    std::function<std::string()> camera_describe;
    /// Copies the M1 image of the newest published frame; false when none yet.
    std::function<bool(ColorImage& m1, std::uint64_t& frame_id, std::uint64_t& sequence)> newest_m1;
    /// Stops publishing (the capture loop drops frames, counted as "held") until resume_stream().
    std::function<void()> hold_stream;
    /// Publishes again, from frames exposed after now (plus a frame period of margin).
    std::function<void()> resume_stream;
    /// The stream's exposure (ms): what the calibration's exposures are relative to.
    double nominal_exposure_ms = 0.0;
    /// Waits (at most timeout_ms) for the first camera frame verified as lit
    /// after `lit_after_ns` (CLOCK_BOOTTIME) and copies it out; only while the
    /// stream is held. Returns empty (and the frame's sensor sequence), else why no frame came.
    std::function<std::string(std::uint64_t lit_after_ns, int timeout_ms, ColorImage& out, std::uint64_t& sequence)>
        grab_lit_after;
    std::string calibration_in_use = "none"; // what start() uploaded
    /// After a calibration's patterns are uploaded: gives the extractor its
    /// noise curve and ring chroma; returns what the reply says of it.
    std::function<std::string(const calib::CalibrationData&)> apply_calibration;
};

/// The calibration rig over the daemon's own camera and MCU path (any camera
/// backend): each capture uploads the duties into both pattern slots, sets the
/// exposure through the MCU's timing when it changes, and returns the first
/// frame verified as lit after the upload. The stream is held meanwhile.
class StreamCalibrationRig final : public calib::CalibrationRig {
public:
    StreamCalibrationRig(const ConsoleHooks& hooks, std::string description);
    [[nodiscard]] Rig rig() const override { return hooks_.config->rig.rig; }
    [[nodiscard]] double nominal_exposure_ms() const override { return hooks_.nominal_exposure_ms; }
    std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) override;
    [[nodiscard]] std::string describe() const override { return description_; }
    /// camera.analogue_gain: the gain the stream runs at (a fixed control,
    /// set at start, that calibration does not change). The tone curve stays
    /// the base class's sRGB, what a libcamera RGB stream delivers.
    [[nodiscard]] double analog_gain() const override { return hooks_.config->camera.analogue_gain; }
    /// Frames captured so far (any thread).
    [[nodiscard]] std::uint64_t frames() const { return frames_.load(); }
    /// Puts the stream's exposure back. Empty on success.
    std::string restore_exposure();
    /// "N frames, sensor sequences A..B" (for the log).
    [[nodiscard]] std::string summary() const;

private:
    const ConsoleHooks& hooks_;
    std::string description_;
    std::atomic<std::uint64_t> frames_{0};
    std::uint64_t first_sequence_ = 0, last_sequence_ = 0; // the calibration thread's
};

class DaemonConsoleBackend final : public console::ConsoleBackend {
public:
    DaemonConsoleBackend(ConsoleHooks hooks, std::string config_text);
    ~DaemonConsoleBackend() override;

    std::vector<std::string> status() override;
    std::vector<std::pair<std::string, std::uint64_t>> health() override;
    std::vector<std::string> config_keys() override;
    std::string config_get(const std::string& key, std::string& value) override;
    std::string config_set(const std::string& key, const std::string& value) override;
    std::string config_save(std::string& where) override;
    int led_count() override;
    std::string led_test(const console::LedTest& test) override;
    std::string capture_to_file(const std::string& path, std::string& info) override;
    std::string acquire_calibration_rig(calib::CalibrationRig*& rig) override;
    void release_calibration_rig() override;
    std::string calibration_path() override;
    std::string upload_calibration(const calib::CalibrationData& data, std::string& info) override;

private:
    ConsoleHooks hooks_;
    std::mutex mutex_;       // everything below
    toml::table pending_;    // the configuration as the console edits it (the file's keys)
    bool pending_ok_ = true; // false: the file did not parse as a table (set/save refused)
    std::unique_ptr<StreamCalibrationRig> calib_rig_;
    std::uint64_t calibration_frames_ = 0; // of finished calibrations
    bool rig_busy_ = false;
    bool led_test_on_ = false;
    std::string led_state_ = "off";
    std::string calibration_in_use_;
    std::uint64_t captures_ = 0, saves_ = 0, uploads_ = 0, led_tests_ = 0;
};

} // namespace rfcam::daemon
