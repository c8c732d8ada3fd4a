// SPDX-License-Identifier: MIT
// Host side of the LED controller protocol: identify, configure, events with gap detection, restore.
#include "mcu_link.hpp"

#include <cerrno>
#include <cstdio>
#include <cstring>

namespace rfcam::mculink {

namespace {

int status_to_errno(uint8_t status) {
    switch (status) {
    case RFC_OK: return 0;
    case RFC_E_BUSY: return -EBUSY;
    case RFC_E_FAULT: return -EPERM;
    case RFC_E_STATE: return -EAGAIN;
    case RFC_E_UNKNOWN: return -EPROTO;
    default: return -EINVAL;
    }
}

} // namespace

std::string hex_byte(uint8_t v) {
    char b[8];
    std::snprintf(b, sizeof b, "0x%02X", static_cast<unsigned>(v));
    return b;
}

McuLink::McuLink(std::unique_ptr<Transport> transport) : McuLink(std::move(transport), Options{}) {}

McuLink::McuLink(std::unique_ptr<Transport> transport, Options options)
    : transport_(std::move(transport)), options_(options) {
    rfc_decoder_init(&dec_);
}

void McuLink::sync_stats() {
    stats_.frames_ok = dec_.stats.frames_ok;
    stats_.crc_errors = dec_.stats.crc_errors;
    stats_.cobs_errors = dec_.stats.cobs_errors;
    stats_.length_errors = dec_.stats.length_errors;
    stats_.overflows = dec_.stats.overflows;
}

void McuLink::on_frame(const rfc_frame& f) {
    if (f.type >= RFC_MSG_ACK && f.type < RFC_EVT_BOOT) {
        if (awaiting_ && f.seq == awaiting_seq_ && !got_reply_) {
            reply_ = f;
            got_reply_ = true;
        } else {
            stats_.stray_replies++;
        }
        return;
    }
    Event e;
    e.seq = f.seq;
    const uint8_t* p = f.payload;
    switch (f.type) {
    case RFC_EVT_BOOT:
        if (f.len < RFC_BOOT_LEN) return;
        e.type = Event::Type::Boot;
        e.reset_cause = p[0];
        // A reset restarts the MCU's counters: not a gap.
        have_event_seq_ = false;
        have_frame_counter_ = false;
        if (contacted_) {
            stats_.resets_seen++;
            if (options_.auto_restore) restore_pending_ = true;
        }
        break;
    case RFC_EVT_FLASH:
        if (f.len < RFC_FLASH_LEN) return;
        e.type = Event::Type::Flash;
        e.frame_counter = rfc_get_u32(p);
        e.slot = p[4];
        e.flags = p[5];
        e.exposure_start_ticks = rfc_get_u64(p + 6);
        e.flash_offset_ticks = rfc_get_u32(p + 14);
        e.flash_lit_ticks = rfc_get_u32(p + 18);
        e.late_ticks = rfc_get_u32(p + 22);
        note_frames(e, 1);
        break;
    case RFC_EVT_UNREPORTED:
        if (f.len < RFC_UNREPORTED_LEN) return;
        e.type = Event::Type::Unreported;
        e.frame_counter = rfc_get_u32(p);
        e.frames_unreported = rfc_get_u32(p + 4);
        e.at_ticks = rfc_get_u64(p + 8);
        if (e.frames_unreported == 0) break; // names no frame: its seq counts, nothing else
        stats_.frames_unreported += e.frames_unreported;
        note_frames(e, e.frames_unreported);
        break;
    case RFC_EVT_FAULT:
        if (f.len < RFC_FAULT_LEN) return;
        e.type = Event::Type::Fault;
        e.fault = p[0];
        e.leds_off = p[1] != 0;
        e.at_ticks = rfc_get_u64(p + 2);
        e.detail = rfc_get_u32(p + 10);
        break;
    default:
        return;
    }
    if (have_event_seq_ && f.seq != next_event_seq_) {
        e.events_lost_before = static_cast<uint8_t>(f.seq - next_event_seq_);
        stats_.events_lost += e.events_lost_before;
    }
    have_event_seq_ = true;
    next_event_seq_ = static_cast<uint8_t>(f.seq + 1u);
    if (e.type == Event::Type::Unreported && e.frames_unreported == 0) return;
    if (events_.size() >= options_.max_queued_events) {
        events_.pop_front(); // the consumer is not keeping up: oldest first
        stats_.events_lost++;
    }
    events_.push_back(e);
}

// Frame-counter continuity over FLASH and UNREPORTED events: e covers `count` frames from
// e.frame_counter on; anything between the previous event's frames and these is missing.
void McuLink::note_frames(Event& e, uint32_t count) {
    if (have_frame_counter_ && e.frame_counter != last_frame_counter_ + 1u) {
        e.frames_missing_before = e.frame_counter - last_frame_counter_ - 1u;
        stats_.frames_missing += e.frames_missing_before;
    }
    have_frame_counter_ = true;
    last_frame_counter_ = e.frame_counter + (count - 1u);
}

// Reads for up to timeout_ms, decoding frames; returns early once the awaited reply is in.
int McuLink::pump(int timeout_ms) {
    uint8_t buf[512];
    int n = transport_->read(buf, timeout_ms);
    if (n < 0) {
        error_ = "transport read failed: " + std::string(std::strerror(-n));
        return n;
    }
    rfc_frame f;
    for (int i = 0; i < n; ++i)
        if (rfc_decoder_feed(&dec_, buf[i], &f)) on_frame(f);
    sync_stats();
    return n;
}

int McuLink::transact(uint8_t type, const uint8_t* payload, size_t len, uint8_t reply_type,
                      rfc_frame* reply) {
    uint8_t wire[RFC_WIRE_MAX];
    uint8_t seq = next_seq_++;
    size_t n = rfc_frame_encode(type, seq, payload, len, wire, sizeof wire);
    if (n == 0) return -EINVAL;
    awaiting_ = true;
    awaiting_seq_ = seq;
    got_reply_ = false;
    const uint64_t timeout_ns = static_cast<uint64_t>(options_.reply_timeout_ms) * 1'000'000u;
    for (int attempt = 0; attempt <= options_.retries; ++attempt) {
        if (attempt > 0) stats_.retransmits++;
        // The same bytes again: the MCU recognizes a retransmission by seq + type + CRC and
        // answers without executing twice.
        int w = transport_->write({wire, n});
        if (w < 0) {
            awaiting_ = false;
            error_ = "transport write failed: " + std::string(std::strerror(-w));
            return w;
        }
        uint64_t deadline = transport_->now_ns() + timeout_ns;
        while (!got_reply_) {
            uint64_t now = transport_->now_ns();
            if (now >= deadline) break;
            int left_ms = static_cast<int>((deadline - now + 999'999u) / 1'000'000u);
            int r = pump(left_ms);
            if (r < 0) {
                awaiting_ = false;
                return r;
            }
        }
        if (got_reply_) break;
    }
    awaiting_ = false;
    if (!got_reply_) {
        stats_.timeouts++;
        error_ = "no reply to command " + hex_byte(type) + " after " +
                 std::to_string(options_.retries + 1) + " tries";
        return -ETIMEDOUT;
    }
    contacted_ = true;
    if (reply_.type == RFC_MSG_ACK) {
        uint8_t st = reply_.len >= RFC_ACK_LEN ? reply_.payload[0] : uint8_t{RFC_E_LENGTH};
        if (st != RFC_OK || reply_type != RFC_MSG_ACK) {
            refusal_ = {type, st, reply_.len >= RFC_ACK_LEN ? rfc_get_u16(reply_.payload + 2)
                                                           : uint16_t{0}};
            error_ = "MCU refused command " + hex_byte(type) + ": status " +
                     std::to_string(st) + " detail " + std::to_string(refusal_.detail);
            return st != RFC_OK ? status_to_errno(st) : -EPROTO;
        }
    } else if (reply_.type != reply_type) {
        error_ = "unexpected reply type " + hex_byte(reply_.type);
        return -EPROTO;
    }
    if (reply) *reply = reply_;
    return 0;
}

void McuLink::after_call() {
    if (restore_pending_ && !restoring_) {
        restore_pending_ = false;
        (void)restore();
    }
}

int McuLink::command(uint8_t type, const uint8_t* payload, size_t len) {
    int r = transact(type, payload, len, RFC_MSG_ACK, nullptr);
    after_call();
    return r;
}

int McuLink::identify(Identity* out) {
    rfc_frame f{};
    int r = transact(RFC_CMD_IDENTIFY, nullptr, 0, RFC_MSG_IDENTIFY_REPLY, &f);
    if (r < 0) return r;
    if (f.len < RFC_IDENTIFY_REPLY_LEN) {
        error_ = "identify reply too short";
        return -EPROTO;
    }
    const uint8_t* p = f.payload;
    Identity id;
    id.proto_version = rfc_get_u16(p);
    id.proto_hash = rfc_get_u32(p + 2);
    id.fw_major = p[6];
    id.fw_minor = p[7];
    id.fw_patch = p[8];
    id.board_flags = p[9];
    id.tick_hz = rfc_get_u32(p + 10);
    id.channels = p[14];
    id.slots = p[15];
    id.duty_max = rfc_get_u16(p + 16);
    id.reset_cause = p[18];
    id.board.assign(reinterpret_cast<const char*>(p + 19),
                    strnlen(reinterpret_cast<const char*>(p + 19), RFC_BOARD_NAME_LEN));
    identity_ = id;
    if (out) *out = id;
    if (id.proto_version != RFC_PROTO_VERSION || id.proto_hash != rfc_proto_hash()) {
        error_ = "protocol mismatch: MCU speaks version " + std::to_string(id.proto_version) +
                 " hash " + std::to_string(id.proto_hash) + ", host version " +
                 std::to_string(RFC_PROTO_VERSION) + " hash " + std::to_string(rfc_proto_hash()) +
                 ": flash matching firmware";
        return -EPROTO;
    }
    if (id.tick_hz == 0) {
        error_ = "MCU reports a zero tick rate";
        return -EPROTO;
    }
    after_call();
    return 0;
}

int McuLink::ping() { return command(RFC_CMD_PING, nullptr, 0); }

int McuLink::set_pattern(unsigned slot, const Duties& duty) {
    if (slot >= RFC_PATTERN_SLOTS) return -EINVAL;
    uint8_t p[RFC_SET_PATTERN_LEN];
    p[0] = static_cast<uint8_t>(slot);
    for (unsigned i = 0; i < RFC_CHANNELS; ++i) rfc_put_u16(p + 1 + 2 * i, duty[i]);
    int r = command(RFC_CMD_SET_PATTERN, p, sizeof p);
    if (r == 0) patterns_[slot] = duty;
    return r;
}

int McuLink::set_limits(uint16_t channel_duty_max, uint32_t total_duty_max) {
    uint8_t p[RFC_SET_LIMITS_LEN];
    rfc_put_u16(p, channel_duty_max);
    rfc_put_u32(p + 2, total_duty_max);
    int r = command(RFC_CMD_SET_LIMITS, p, sizeof p);
    if (r == 0) limits_ = std::make_pair(channel_duty_max, total_duty_max);
    return r;
}

int McuLink::set_timing(const Timing& t) {
    uint8_t p[RFC_SET_TIMING_LEN];
    rfc_put_u32(p, t.frame_period_us);
    rfc_put_u32(p + 4, t.exposure_us);
    rfc_put_u32(p + 8, t.flash_delay_us);
    rfc_put_u32(p + 12, t.flash_window_us);
    rfc_put_u32(p + 16, t.pwm_period_us);
    int r = command(RFC_CMD_SET_TIMING, p, sizeof p);
    if (r == 0) timing_ = t;
    return r;
}

int McuLink::set_mode(TriggerMode trigger, SelectMode select, unsigned slot) {
    uint8_t p[RFC_SET_MODE_LEN] = {static_cast<uint8_t>(trigger), static_cast<uint8_t>(select),
                                   static_cast<uint8_t>(slot)};
    int r = command(RFC_CMD_SET_MODE, p, sizeof p);
    if (r == 0) {
        if (trigger == TriggerMode::Idle)
            mode_.reset();
        else
            mode_ = std::array<uint8_t, 3>{p[0], p[1], p[2]};
    }
    return r;
}

int McuLink::select_pattern(unsigned slot) {
    uint8_t p[1] = {static_cast<uint8_t>(slot)};
    int r = command(RFC_CMD_SELECT_PATTERN, p, sizeof p);
    if (r == 0 && mode_) (*mode_)[2] = p[0];
    return r;
}

int McuLink::get_status(Status* out) {
    rfc_frame f{};
    int r = transact(RFC_CMD_GET_STATUS, nullptr, 0, RFC_MSG_STATUS_REPLY, &f);
    after_call();
    if (r < 0) return r;
    if (f.len < RFC_STATUS_REPLY_LEN) return -EPROTO;
    const uint8_t* p = f.payload;
    Status s;
    s.trigger_mode = p[0];
    s.select_mode = p[1];
    s.leds_on = p[2] != 0;
    s.fault = p[3];
    s.frame_counter = rfc_get_u32(p + 4);
    s.now_ticks = rfc_get_u64(p + 8);
    s.crc_errors = rfc_get_u16(p + 16);
    s.frame_errors = rfc_get_u16(p + 18);
    s.overflows = rfc_get_u16(p + 20);
    s.unknown = rfc_get_u16(p + 22);
    s.duplicates = rfc_get_u16(p + 24);
    s.events_dropped = rfc_get_u16(p + 26);
    s.patterns_valid = p[28];
    s.reset_cause = p[29];
    s.host_timeout_ms = rfc_get_u32(p + 30);
    if (out) *out = s;
    return 0;
}

int McuLink::set_safety(uint32_t host_timeout_ms) {
    uint8_t p[RFC_SET_SAFETY_LEN];
    rfc_put_u32(p, host_timeout_ms);
    int r = command(RFC_CMD_SET_SAFETY, p, sizeof p);
    if (r == 0) safety_ms_ = host_timeout_ms;
    return r;
}

int McuLink::clear_fault() { return command(RFC_CMD_CLEAR_FAULT, nullptr, 0); }

int McuLink::stop() {
    int r = command(RFC_CMD_STOP, nullptr, 0);
    if (r == 0) mode_.reset();
    return r;
}

std::optional<Event> McuLink::next_event(int timeout_ms) {
    uint64_t deadline = transport_->now_ns() + static_cast<uint64_t>(timeout_ms) * 1'000'000u;
    while (events_.empty()) {
        uint64_t now = transport_->now_ns();
        if (now >= deadline) break;
        int left_ms = static_cast<int>((deadline - now + 999'999u) / 1'000'000u);
        if (pump(left_ms) < 0) break;
    }
    after_call();
    if (events_.empty()) return std::nullopt;
    Event e = events_.front();
    events_.pop_front();
    return e;
}

int McuLink::restore() {
    restoring_ = true;
    stats_.restores++;
    int r = 0;
    auto step = [&](int v) {
        if (r == 0 && v < 0) r = v;
    };
    // A reset MCU has no fault latched; a restore after a host-side reconnect may.
    if (safety_ms_) step(set_safety(*safety_ms_));
    if (limits_) step(set_limits(limits_->first, limits_->second));
    if (timing_) {
        if (mode_) step(command(RFC_CMD_STOP, nullptr, 0));
        step(set_timing(*timing_));
    }
    for (unsigned s = 0; s < RFC_PATTERN_SLOTS; ++s)
        if (patterns_[s]) step(set_pattern(s, *patterns_[s]));
    if (mode_) {
        auto m = *mode_;
        step(set_mode(static_cast<TriggerMode>(m[0]), static_cast<SelectMode>(m[1]), m[2]));
    }
    restoring_ = false;
    return r;
}

int McuLink::reconnect() {
    int r = transport_->reopen();
    if (r < 0) {
        error_ = "reopen failed: " + std::string(std::strerror(-r));
        return r;
    }
    dec_.n = 0; // a partial frame from before the reopen is gone; the counters stay
    dec_.overflow = false;
    have_event_seq_ = false;
    have_frame_counter_ = false;
    r = identify(nullptr);
    if (r < 0) return r;
    restore_pending_ = false;
    return restore();
}

} // namespace rfcam::mculink
