// SPDX-License-Identifier: MIT
// The LED controller: configures the MCU from the rig file and turns its flash events into host-time reports.
//
// The MCU link (drivers/mculink) runs on this module's own thread: it uploads
// M1 and M2 (from the rig's hues), the timing (frame period from the camera
// rate, exposure, flash window), starts master mode, keeps the link alive,
// and for each FLASH event adds a FlashReport to the ReportBook. MCU ticks
// become CLOCK_BOOTTIME by a clock map measured from GET_STATUS round trips
// (the sample with the shortest round trip wins), refreshed every few
// seconds and after every MCU reset.
#pragma once

#include "config.hpp"
#include "health.hpp"
#include "pairing.hpp"

#include <mcu_link.hpp>
#include <rfcam/gpio/gpio_chip.hpp>

#include <atomic>
#include <memory>
#include <string>
#include <thread>

namespace rfcam::daemon {

class LedController {
public:
    LedController(std::unique_ptr<mculink::Transport> transport, const LedSettings& settings, const Rig& rig,
                  ReportBook& book, Health& health);
    ~LedController();

    /// Identify, upload, start. 0 or a negative errno; error() says what failed.
    int start(double fps, std::uint32_t exposure_us, gpio::GpioChip* select_chip = nullptr, int select_line = -1);
    void stop();
    [[nodiscard]] const std::string& error() const { return error_; }
    [[nodiscard]] std::string identity() const { return identity_; }

    /// The MCU's duty table of a pattern (exposed for tests).
    static mculink::Duties duties(const std::vector<float>& duty);

private:
    void loop();
    int sync_clock();
    int fail(int err, const std::string& what);

    std::unique_ptr<mculink::McuLink> link_;
    LedSettings settings_;
    Rig rig_;
    ReportBook& book_;
    Health& health_;
    gpio::GpioChip* select_chip_ = nullptr;
    int select_line_ = -1;
    std::thread thread_;
    std::atomic<bool> stop_{false};
    bool running_ = false;
    std::uint32_t tick_hz_ = 1;
    std::int64_t offset_ns_ = 0; // host ns of MCU tick 0
    std::uint32_t epoch_ = 0;
    std::string identity_;
    std::string error_;
};

} // namespace rfcam::daemon
