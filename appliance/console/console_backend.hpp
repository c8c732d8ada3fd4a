// SPDX-License-Identifier: MIT
// What the serial console needs from the daemon: status, health, configuration, LED tests, capture, calibration.
//
// rfcamd implements this; SimConsoleBackend implements it in-process over the
// virtual rig and a simulated MCU. Every call returns an empty string on
// success, else a one-line reason (shown as "error: <reason>"). Calls come
// from the console thread, and calibration calls from the calibration thread,
// so an implementation must be thread-safe and must never block on the
// capture loop: the console is not allowed to stall capture or streaming.
#pragma once

#include "calibration_file.hpp"
#include "calibration_rig.hpp"

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace rfcam::console {

/// An LED test the `led` and `pattern` commands ask for.
struct LedTest {
    enum class Kind { Off, Led, Channel, Pattern };
    Kind kind = Kind::Off;
    int led = 0;       // Led, Channel: 0..N-1
    int channel = 0;   // Channel: 0 R, 1 G, 2 B
    double duty = 0.0; // Channel: [0, 1]; Led: all three sub-LEDs at this duty
    int slot = 0;      // Pattern: 0 H, 1 H-bar
};

class ConsoleBackend {
public:
    virtual ~ConsoleBackend() = default;

    /// Lines for `status` (state, mode, frame rate, calibration in use, ...).
    virtual std::vector<std::string> status() = 0;
    /// Counters for `health` (dropped frames, MCU link errors, ...), in a stable order.
    virtual std::vector<std::pair<std::string, std::uint64_t>> health() = 0;

    /// Every configuration key `get` lists, in a stable order.
    virtual std::vector<std::string> config_keys() = 0;
    virtual std::string config_get(const std::string& key, std::string& value) = 0;
    /// Validates and applies (not persisted until config_save).
    virtual std::string config_set(const std::string& key, const std::string& value) = 0;
    /// Persists the configuration atomically; `where` names the file.
    virtual std::string config_save(std::string& where) = 0;

    /// Number of LEDs (the `led` command's range).
    virtual int led_count() = 0;
    /// Lights an LED test (Off: back to normal operation).
    virtual std::string led_test(const LedTest& test) = 0;

    /// Captures one frame to `path` (PNG); `info` describes it ("640x480, pattern H").
    virtual std::string capture_to_file(const std::string& path, std::string& info) = 0;

    /// Takes the camera and the LEDs for calibration (streaming paused or
    /// interleaved as the daemon chooses) until release_calibration_rig().
    virtual std::string acquire_calibration_rig(calib::CalibrationRig*& rig) = 0;
    virtual void release_calibration_rig() = 0;
    /// Where the calibration file lives (written atomically, PATH.prev kept).
    virtual std::string calibration_path() = 0;
    /// Uploads the H / H-bar table to the MCU and starts using the calibration.
    virtual std::string upload_calibration(const calib::CalibrationData& data, std::string& info) = 0;
};

} // namespace rfcam::console
