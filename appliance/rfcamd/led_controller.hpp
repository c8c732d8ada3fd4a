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
//
// Recovery (docs/daemon.md, "Recovery"): a FAULT event (host silence after a
// daemon stall, or any other), a BOOT after first contact, a failed ping, or
// a periodic GET_STATUS that finds the MCU faulted or idle makes the loop
// re-arm the MCU (CLEAR_FAULT, the cached configuration, master mode) and
// check that it runs; a failed attempt is retried with backoff (100 ms
// doubling to 5 s). Each success is counted by cause in Health.
#pragma once

#include "config.hpp"
#include "health.hpp"
#include "pairing.hpp"

#include <mcu_link.hpp>
#include <rfcam/gpio/gpio_chip.hpp>

#include <array>
#include <atomic>
#include <optional>
#include <memory>
#include <mutex>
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

    /// The patterns H and H-bar to upload at start (a calibration); without
    /// this call start() uploads the rig's ideal HSV duties. Before start().
    void set_initial_patterns(const mculink::Duties& h, const mculink::Duties& hbar);
    /// Uploads H and H-bar (slots 0 and 1) and keeps them as the patterns in
    /// use (restore_patterns() goes back to them). Any thread; waits at most
    /// for one turn of the controller's loop. 0 or a negative errno.
    int upload_patterns(const mculink::Duties& h, const mculink::Duties& hbar);
    /// Lights `duty` in both slots (an LED test: every frame gets it) without
    /// changing the patterns in use. 0 or a negative errno.
    int light_test(const mculink::Duties& duty);
    /// Uploads the patterns in use again (the end of an LED test).
    int restore_patterns();
    /// Changes the exposure (the trigger pulse, which is the sensor's exposure
    /// in external-trigger mode) and the flash window with it: STOP,
    /// SET_TIMING, then master mode again (SET_TIMING is refused while
    /// running). The frame period stays. On a refusal the previous timing is
    /// put back. 0 or a negative errno; `why` says what failed. After start().
    int set_exposure(std::uint32_t exposure_us, std::string& why);
    /// The exposure the MCU runs now (us).
    [[nodiscard]] std::uint32_t exposure_us() const { return exposure_us_.load(); }
    /// The patterns in use (H, H-bar). After start().
    std::array<mculink::Duties, 2> patterns();
    /// GET_STATUS, for the console. 0 or a negative errno.
    int status(mculink::Status& out);
    /// The link's counters (frames, CRC errors, timeouts, frames_unreported).
    mculink::LinkStats link_stats();
    /// Frames the MCU ran without trigger or light in a stall and named in UNREPORTED events
    /// (docs/mcu-protocol.md): lost, never tagged. Any thread, lock-free.
    [[nodiscard]] std::uint64_t frames_unreported() const { return frames_unreported_.load(); }

    /// The MCU's duty table of a pattern (exposed for tests).
    static mculink::Duties duties(const std::vector<float>& duty);

private:
    void loop();
    int sync_clock();
    /// Asks for a re-arm (from the loop): the first request after a quiet
    /// period is tried at once, repeated trouble waits for the backoff.
    void request_recovery(RecoveryCause cause, std::uint64_t now);
    /// One re-arm attempt: status, reconnect if unanswered, clear the fault,
    /// restore, master mode, verify. 0 or a negative errno.
    int rearm(bool& changed);
    /// GET_STATUS: a request when the MCU is faulted or not in master mode.
    void check_armed(std::uint64_t now);
    [[nodiscard]] mculink::Timing timing_for(std::uint32_t exposure_us) const;
    int fail(int err, const std::string& what);

    // The link is not thread-safe: the loop holds link_mutex_ for each turn and
    // yields it when another thread (console, calibration) waits for it.
    std::unique_ptr<mculink::McuLink> link_;
    std::mutex link_mutex_;
    std::atomic<int> link_waiters_{0};
    std::optional<std::array<mculink::Duties, 2>> patterns_; // in use; empty: the rig's ideal duties
    LedSettings settings_;
    Rig rig_;
    ReportBook& book_;
    Health& health_;
    gpio::GpioChip* select_chip_ = nullptr;
    int select_line_ = -1;
    std::uint32_t frame_period_us_ = 0;
    std::uint32_t start_exposure_us_ = 0;   // the exposure start() was given (the flash window's reference)
    std::atomic<std::uint32_t> exposure_us_{0};
    std::atomic<std::uint64_t> frames_unreported_{0};
    std::thread thread_;
    std::atomic<bool> stop_{false};
    bool running_ = false;
    std::uint32_t tick_hz_ = 1;
    std::int64_t offset_ns_ = 0; // host ns of MCU tick 0
    std::uint32_t epoch_ = 0;
    // Recovery state (the loop's thread only).
    bool recovery_pending_ = false;
    RecoveryCause recovery_cause_ = RecoveryCause::Other;
    std::uint64_t recovery_due_ns_ = 0;     // next attempt
    std::uint64_t recovery_backoff_ns_ = 0; // wait after the next failure
    std::uint64_t last_recovery_ns_ = 0;    // last success (0: none)
    std::uint64_t armed_at_ticks_ = 0;      // MCU time of the last verified re-arm (this boot): older FAULTs are done
    std::string identity_;
    std::string error_;
};

} // namespace rfcam::daemon
