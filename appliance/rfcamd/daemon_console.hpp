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

#include <functional>
#include <memory>
#include <mutex>

namespace rfcam::calib {
class VirtualCalibrationRig;
}

namespace rfcam::daemon {

/// What the backend reads from and asks of the daemon.
struct ConsoleHooks {
    const DaemonConfig* config = nullptr;
    Health* health = nullptr;
    LedController* leds = nullptr;           // null: led.link = "none" / "replay"
    const sim::RingModel* virtual_ring = nullptr; // the virtual rig's ring (its true responses); null on hardware
    std::function<std::string()> camera_describe;
    /// Copies the M1 image of the newest published frame; false when none yet.
    std::function<bool(ColorImage& m1, std::uint64_t& frame_id, std::uint64_t& sequence)> newest_m1;
    /// Stops publishing (the capture loop drops frames, counted as "held") until resume_stream().
    std::function<void()> hold_stream;
    /// Publishes again, from frames exposed after now (plus a frame period of margin).
    std::function<void()> resume_stream;
    std::string calibration_in_use = "none"; // what start() uploaded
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
    std::unique_ptr<calib::VirtualCalibrationRig> calib_rig_;
    bool rig_busy_ = false;
    bool led_test_on_ = false;
    std::string led_state_ = "off";
    std::string calibration_in_use_;
    std::uint64_t captures_ = 0, saves_ = 0, uploads_ = 0, led_tests_ = 0;
};

} // namespace rfcam::daemon
