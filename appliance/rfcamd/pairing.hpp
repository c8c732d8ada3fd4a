// SPDX-License-Identifier: MIT
// Pairing: each camera frame gets the pattern the MCU reported for it (verified), then sliding (M1, M2) pairs.
//
// Verification, never inference: a frame is tagged only when exactly one
// unused flash report has its exposure start within tolerance of the
// frame's SensorTimestamp, the report says the flash was lit in full, and
// the MCU frame counter advanced by as much as the sensor sequence since the
// last tagged frame (same MCU boot). Anything else drops the frame, counted
// by reason. Sliding pairs: each tagged frame pairs with the latest tagged
// frame of the other pattern if that one is at most max_gap periods older.
#pragma once

#include <array>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <optional>
#include <string_view>

namespace rfcam::daemon {

/// One flash as the LED controller reported it, in host time.
struct FlashReport {
    std::uint32_t frame_counter = 0;
    std::uint8_t slot = 0;              // 0 = H (M1), 1 = H-bar (M2)
    bool full = true;                   // lit for the whole window (no SKIPPED/LATE/CLIPPED flag)
    std::uint64_t exposure_start_ns = 0; // CLOCK_BOOTTIME
    std::uint32_t mcu_epoch = 0;        // increments when the MCU reboots
};

/// Reports waiting for their frames (bounded; the oldest fall out).
class ReportBook {
public:
    void add(const FlashReport& r);
    enum class Find { None, One, Ambiguous };
    /// Finds unused reports within tolerance of t_ns; One marks it used.
    Find take(std::uint64_t t_ns, std::uint64_t tolerance_ns, FlashReport& out);
    /// Waits until a report newer than t_ns may have arrived or timeout.
    void wait_after(std::uint64_t t_ns, int timeout_ms);
    void clear();

private:
    struct Entry {
        FlashReport r;
        bool used = false;
    };
    std::mutex mutex_;
    std::condition_variable cv_;
    std::deque<Entry> entries_;
    std::uint64_t newest_ns_ = 0;
};

enum class DropReason : int { SensorGap, Untagged, Ambiguous, BadFlash, CounterMismatch, Overrun, Held, Count };
std::string_view drop_reason_name(DropReason r);

struct TagResult {
    bool ok = false;
    DropReason reason = DropReason::Untagged;
    FlashReport report;
};

/// Tags frames in sensor order.
class FrameTagger {
public:
    FrameTagger(std::int64_t tolerance_ns, std::int64_t offset_ns) : tolerance_ns_(tolerance_ns), offset_ns_(offset_ns) {}
    /// Matches a frame against the book (which the caller may have waited on).
    TagResult tag(std::uint64_t sequence, std::uint64_t sensor_timestamp_ns, ReportBook& book);

private:
    std::int64_t tolerance_ns_, offset_ns_;
    bool have_anchor_ = false;
    std::uint64_t anchor_sequence_ = 0;
    std::uint32_t anchor_counter_ = 0, anchor_epoch_ = 0;
};

/// Tagged frame as the pairer sees it (the pixels stay with the caller, by `slot_index`).
struct TaggedFrame {
    int buffer = -1; // caller's buffer
    std::uint64_t sequence = 0;
    std::uint64_t timestamp_ns = 0;
    FlashReport report;
};

struct Pair {
    TaggedFrame m1, m2;
    bool newest_is_m2 = false;
};

class SlidingPairer {
public:
    explicit SlidingPairer(std::uint64_t max_gap_ns) : max_gap_ns_(max_gap_ns) {}
    /// Adds a tagged frame; a pair when the other pattern's latest frame is recent enough.
    /// `evicted` receives the buffer no longer held (the frame this one replaces), or -1.
    std::optional<Pair> add(const TaggedFrame& f, int& evicted);
    /// The buffers it holds (for recycling at shutdown).
    [[nodiscard]] std::array<int, 2> held() const;
    std::uint64_t stale = 0;   // partner too old: no pair
    std::uint64_t repeats = 0; // same pattern twice in a row (verified, so still usable)

private:
    std::uint64_t max_gap_ns_;
    std::array<std::optional<TaggedFrame>, 2> latest_;
    int last_slot_ = -1;
};

} // namespace rfcam::daemon
