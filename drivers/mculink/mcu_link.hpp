// SPDX-License-Identifier: MIT
// Host side of the LED controller protocol: identify, configure, events with gap detection, restore.
#pragma once

#include "transport.hpp"

#include <rfc_frame.h>

#include <array>
#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>

namespace rfcam::mculink {

enum class TriggerMode : uint8_t {
    Idle = RFC_TRIG_IDLE,
    Master = RFC_TRIG_MASTER,
    Follower = RFC_TRIG_FOLLOWER,
    Continuous = RFC_TRIG_CONTINUOUS,
};

enum class SelectMode : uint8_t {
    Alternate = RFC_SEL_ALTERNATE,
    Gpio = RFC_SEL_GPIO,
    Command = RFC_SEL_COMMAND,
};

using Duties = std::array<uint16_t, RFC_CHANNELS>;

struct Identity {
    uint16_t proto_version = 0;
    uint32_t proto_hash = 0;
    uint8_t fw_major = 0, fw_minor = 0, fw_patch = 0;
    uint8_t board_flags = 0;
    uint32_t tick_hz = 0;
    uint8_t channels = 0, slots = 0;
    uint16_t duty_max = 0;
    uint8_t reset_cause = 0;
    std::string board;
};

struct Timing {
    uint32_t frame_period_us = 33333;
    uint32_t exposure_us = 10000;
    uint32_t flash_delay_us = 500;
    uint32_t flash_window_us = 5000;
    uint32_t pwm_period_us = 1000;
};

struct Status {
    uint8_t trigger_mode = 0, select_mode = 0;
    bool leds_on = false;
    uint8_t fault = 0;
    uint32_t frame_counter = 0;
    uint64_t now_ticks = 0;
    uint16_t crc_errors = 0, frame_errors = 0, overflows = 0, unknown = 0, duplicates = 0;
    uint16_t events_dropped = 0;
    uint8_t patterns_valid = 0, reset_cause = 0;
    uint32_t host_timeout_ms = 0;
};

struct Event {
    // Unreported: frames frame_counter .. frame_counter + frames_unreported - 1 ran without
    // trigger or light during a stall (after the first RFC_MAX_SKIP_EVENTS skipped ones) and
    // have no Flash event of their own; at_ticks is the first one's slot on the frame grid.
    enum class Type : uint8_t { Boot, Flash, Fault, Unreported } type = Type::Flash;
    uint8_t seq = 0;
    uint32_t events_lost_before = 0; // gap in the event sequence just before this event
    // Flash (and Unreported: the first frame of the range)
    uint32_t frame_counter = 0;
    uint32_t frames_missing_before = 0; // frame counters neither reported nor named unreported since the previous one
    uint32_t frames_unreported = 0;     // Unreported: how many frames the range holds
    uint8_t slot = 0;
    uint8_t flags = 0; // RFC_FLASH_*
    uint64_t exposure_start_ticks = 0;
    uint32_t flash_offset_ticks = 0, flash_lit_ticks = 0, late_ticks = 0;
    // Fault / Boot
    uint8_t fault = 0;
    bool leds_off = false;
    uint64_t at_ticks = 0;
    uint32_t detail = 0;
    uint8_t reset_cause = 0;
};

struct LinkStats {
    uint32_t frames_ok = 0, crc_errors = 0, cobs_errors = 0, length_errors = 0, overflows = 0;
    uint32_t retransmits = 0;       // commands sent again after a missing reply
    uint32_t timeouts = 0;          // commands that never got a reply
    uint32_t stray_replies = 0;     // replies to no outstanding command (late duplicates)
    uint32_t events_lost = 0;       // gaps in the MCU event sequence
    uint32_t frames_missing = 0;    // gaps in the flash frame counters (lost FLASH/UNREPORTED events)
    uint32_t frames_unreported = 0; // frames the MCU named in UNREPORTED events (stalls): no light
    uint32_t resets_seen = 0;       // BOOT events after the first contact
    uint32_t restores = 0;
};

// Outcome of the last command the MCU answered with an error.
struct Refusal {
    uint8_t cmd = 0;
    uint8_t status = RFC_OK; // rfc_status
    uint16_t detail = 0;
};

/// "0x05": a command or message type as the protocol spec (rfc_proto.h) writes it.
std::string hex_byte(uint8_t v);

class McuLink {
public:
    struct Options {
        int reply_timeout_ms = 100;
        int retries = 5;
        // Re-sends the cached configuration (and mode) when the MCU reports a reset.
        bool auto_restore = true;
        size_t max_queued_events = 4096;
    };

    explicit McuLink(std::unique_ptr<Transport> transport);
    McuLink(std::unique_ptr<Transport> transport, Options options);

    // Each command returns 0, or a negative errno: -ETIMEDOUT (no reply after the retries),
    // -EPROTO (identify: protocol version or hash differ), -EINVAL (value refused: range,
    // length, limits; see refusal()), -EBUSY (stop first), -EPERM (fault latched), -EAGAIN
    // (missing pattern or timing), -EIO (transport).
    int identify(Identity* out = nullptr);
    int ping();
    int set_pattern(unsigned slot, const Duties& duty);
    int set_limits(uint16_t channel_duty_max, uint32_t total_duty_max);
    int set_timing(const Timing& timing);
    int set_mode(TriggerMode trigger, SelectMode select, unsigned slot);
    int select_pattern(unsigned slot);
    int get_status(Status* out);
    int set_safety(uint32_t host_timeout_ms);
    int clear_fault();
    int stop();

    // Next event, waiting up to timeout_ms. Events that arrive while a command waits for its
    // reply are queued, so none is lost to the command path.
    std::optional<Event> next_event(int timeout_ms);

    // Replays the cached configuration: safety, limits, timing, patterns, then the mode.
    int restore();
    // Reopens the transport, identifies and restores.
    int reconnect();

    const Identity& identity() const { return identity_; }
    const LinkStats& stats() const { return stats_; }
    const Refusal& refusal() const { return refusal_; }
    const std::string& error() const { return error_; }
    Transport& transport() { return *transport_; }

private:
    int transact(uint8_t type, const uint8_t* payload, size_t len, uint8_t reply_type,
                 rfc_frame* reply);
    int command(uint8_t type, const uint8_t* payload, size_t len);
    int pump(int timeout_ms);
    void on_frame(const rfc_frame& f);
    void note_frames(Event& e, uint32_t count);
    void after_call();
    void sync_stats();

    std::unique_ptr<Transport> transport_;
    Options options_;
    rfc_decoder dec_{};
    uint8_t next_seq_ = 1;
    bool awaiting_ = false;
    uint8_t awaiting_seq_ = 0;
    bool got_reply_ = false;
    rfc_frame reply_{};
    std::deque<Event> events_;
    bool have_event_seq_ = false;
    uint8_t next_event_seq_ = 0;
    bool have_frame_counter_ = false;
    uint32_t last_frame_counter_ = 0;
    bool contacted_ = false;
    bool restore_pending_ = false;
    bool restoring_ = false;
    Identity identity_;
    LinkStats stats_;
    Refusal refusal_;
    std::string error_;

    // What restore() replays.
    std::optional<uint32_t> safety_ms_;
    std::optional<std::pair<uint16_t, uint32_t>> limits_;
    std::optional<Timing> timing_;
    std::array<std::optional<Duties>, RFC_PATTERN_SLOTS> patterns_;
    std::optional<std::array<uint8_t, 3>> mode_;
};

} // namespace rfcam::mculink
