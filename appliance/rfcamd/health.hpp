// SPDX-License-Identifier: MIT
// Health counters: what the daemon did, readable from any thread (status requests, periodic log).
#pragma once

#include "pairing.hpp"

#include <array>
#include <atomic>
#include <cstdint>

namespace rfcam::daemon {

/// Why the LED controller re-armed the MCU (docs/daemon.md, "Recovery").
enum class RecoveryCause : int {
    HostSilence, // FAULT 1: the MCU heard nothing for host_timeout_ms (the daemon stalled) and turned the LEDs off
    McuReset,    // BOOT after first contact: the MCU rebooted
    LinkError,   // commands went unanswered: the link was reopened
    Other,       // any other fault (PATTERN_INVALID), or the MCU found idle without a FAULT event
    Count
};
const char* recovery_cause_name(RecoveryCause c);
/// "none", "host_silence", "pattern_invalid", else "other" (docs/mcu-protocol.md, FAULT).
const char* mcu_fault_name(int fault);

struct Health {
    std::atomic<std::uint64_t> frames_captured{0};
    std::array<std::atomic<std::uint64_t>, static_cast<int>(DropReason::Count)> dropped{};
    std::atomic<std::uint64_t> frames_tagged{0};
    std::atomic<std::uint64_t> pairs{0};
    std::atomic<std::uint64_t> pairs_stale{0};
    std::atomic<std::uint64_t> pattern_repeats{0};
    std::atomic<std::uint64_t> pairs_skipped_busy{0}; // extraction behind: older pair replaced by a newer one
    std::atomic<std::uint64_t> frames_published{0};
    std::atomic<std::uint64_t> pairs_averaged{0};   // pairs that went into an average (pipeline.average_pairs > 1)
    std::atomic<std::uint64_t> average_restarts{0}; // averages begun again because the scene moved
    std::atomic<std::uint64_t> extraction_us_last{0};
    std::atomic<std::uint64_t> extraction_us_max{0};
    std::atomic<std::uint64_t> extraction_us_total{0};
    std::atomic<std::uint64_t> clients_connected{0};
    std::atomic<std::uint64_t> clients_total{0};
    std::atomic<std::uint64_t> clients_rejected{0};
    std::atomic<std::uint64_t> clients_closed_slow{0};
    std::atomic<std::uint64_t> clients_closed_idle{0};
    std::atomic<std::uint64_t> request_errors{0};
    std::atomic<std::uint64_t> frames_sent{0};
    std::atomic<std::uint64_t> frames_skipped_clients{0};
    std::atomic<int> mcu_state{0}; // 0 down, 1 up, 2 reconnecting
    std::atomic<std::uint64_t> mcu_resets{0};
    std::atomic<std::uint64_t> mcu_reports{0};
    std::atomic<std::uint64_t> mcu_events_lost{0};
    std::atomic<int> mcu_fault{0};      // the MCU's latched fault as last seen (RFC_FAULT_*), 0 none
    std::atomic<bool> mcu_armed{false}; // master mode running as configured (false from a fault until re-armed)
    std::array<std::atomic<std::uint64_t>, static_cast<int>(RecoveryCause::Count)> mcu_recoveries{}; // successful, by cause
    std::atomic<std::uint64_t> mcu_recovery_failures{0}; // re-arm attempts that failed (retried with backoff)
    std::atomic<std::uint64_t> strobe_events{0};
    std::atomic<std::uint64_t> started_ns{0};
    std::atomic<std::uint64_t> last_published_ns{0}; // CLOCK_BOOTTIME of the newest published frame, 0 none yet
    std::atomic<std::uint64_t> stall_ns{0}; // running time (stopped time not counted) with nothing published

    [[nodiscard]] std::uint64_t mcu_recoveries_total() const {
        std::uint64_t n = 0;
        for (const auto& r : mcu_recoveries) n += r.load();
        return n;
    }
    void count_recovery(RecoveryCause c) { ++mcu_recoveries[static_cast<std::size_t>(c)]; }

    [[nodiscard]] std::uint64_t dropped_total() const {
        std::uint64_t n = 0;
        for (const auto& d : dropped) n += d.load();
        return n;
    }
    void count_drop(DropReason r) { ++dropped[static_cast<std::size_t>(r)]; }
};

} // namespace rfcam::daemon
