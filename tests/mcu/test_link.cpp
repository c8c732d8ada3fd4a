// SPDX-License-Identifier: MIT
// Core and host link together on the host HAL: modes, flash reports, safety, retransmission, reset.
#include "mcu_test_util.hpp"

#include <cerrno>
#include <doctest/doctest.h>
#include <serial_port.hpp>

#include <cstring>
#include <fcntl.h>
#include <unistd.h>

using namespace rfcam;
using mculink::Event;
using mculink::SelectMode;
using mculink::TriggerMode;
using mcutest::SimRig;

namespace {

mculink::Timing fps30() {
    mculink::Timing t;
    t.frame_period_us = 33333;
    t.exposure_us = 10000;
    t.flash_delay_us = 1000;
    t.flash_window_us = 5000;
    t.pwm_period_us = 1000;
    return t;
}

} // namespace

TEST_CASE("boot: outputs off, BOOT event, identify reports version and protocol hash") {
    SimRig rig;
    CHECK(rig.mcu.lit_mask() == 0);
    CHECK_FALSE(rig.mcu.trigger());
    mculink::Identity id;
    REQUIRE(rig.link->identify(&id) == 0);
    CHECK(id.proto_version == RFC_PROTO_VERSION);
    CHECK(id.proto_hash == rfc_proto_hash());
    CHECK(id.tick_hz == 1'000'000u);
    CHECK(id.channels == 24);
    CHECK(id.slots == 2);
    CHECK(id.duty_max == 4095);
    CHECK(id.board == "host-sim");
    CHECK((id.board_flags & RFC_BOARD_HOST_SIM) != 0);
    auto boot = rig.link->next_event(10);
    REQUIRE(boot);
    CHECK(boot->type == Event::Type::Boot);
    CHECK(boot->reset_cause == RFC_RESET_POWER);
}

TEST_CASE("master mode at 30 fps: exact period, alternating slots, increasing counters") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    auto ev = rig.collect(Event::Type::Flash, 61, 3000);
    REQUIRE(ev.size() == 61);
    uint64_t total = ev.back().exposure_start_ticks - ev.front().exposure_start_ticks;
    CHECK(total == 60u * 33333u); // 1 MHz ticks: 60 periods of 33333 us
    for (size_t i = 0; i < ev.size(); ++i) {
        CHECK(ev[i].flags == 0);
        CHECK(ev[i].slot == i % 2);
        CHECK(ev[i].flash_offset_ticks == 1000);
        CHECK(ev[i].flash_lit_ticks == 5000);
        if (i) {
            CHECK(ev[i].frame_counter == ev[i - 1].frame_counter + 1);
            CHECK(ev[i].exposure_start_ticks - ev[i - 1].exposure_start_ticks == 33333);
        }
    }
    CHECK(rig.link->stats().events_lost == 0);
    CHECK(rig.link->stats().frames_missing == 0);
}

TEST_CASE("a stall: missed frames are reported skipped, a late frame moves, the grid holds") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    auto before = rig.collect(Event::Type::Flash, 2, 200);
    REQUIRE(before.size() == 2);
    const uint64_t grid0 = before[0].exposure_start_ticks;
    const uint64_t next_slot = grid0 + 2u * 33333u; // frame counter before[0] + 2
    rig.mcu.advance_to(next_slot - 100);
    rig.mcu.stall_until(next_slot + 2u * 33333u + 300u); // 2 frames missed, the third 300 us late
    auto ev = rig.collect(Event::Type::Flash, 5, 300);
    REQUIRE(ev.size() == 5);
    for (size_t i = 0; i < ev.size(); ++i) {
        CHECK(ev[i].frame_counter == before[0].frame_counter + 2 + i);
        CHECK(ev[i].slot == (before[0].slot + i) % 2); // alternation survives the stall
    }
    CHECK(ev[0].flags == (RFC_FLASH_SKIPPED | RFC_FLASH_LATE));
    CHECK(ev[1].flags == (RFC_FLASH_SKIPPED | RFC_FLASH_LATE));
    CHECK(ev[0].flash_lit_ticks == 0);
    CHECK(ev[2].flags == RFC_FLASH_LATE);
    CHECK(ev[2].late_ticks == 300);
    CHECK(ev[2].exposure_start_ticks == next_slot + 2u * 33333u + 300u); // moved to when it ran
    CHECK(ev[2].flash_lit_ticks == 5000);                                 // still a full flash
    CHECK(ev[3].flags == 0);
    CHECK(ev[3].exposure_start_ticks == grid0 + 5u * 33333u); // back on the grid
    CHECK(rig.link->stats().frames_missing == 0); // skipped frames are reported, not lost
}

TEST_CASE("a long stall: 8 frames reported skipped, the rest as one UNREPORTED range, every counter accounted") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    auto before = rig.collect(Event::Type::Flash, 2, 200);
    REQUIRE(before.size() == 2);
    const uint32_t k = before[0].frame_counter;
    const uint64_t slot0 = before[0].exposure_start_ticks + 2u * 33333u; // frame k + 2
    rig.mcu.advance_to(slot0 - 100);
    rig.mcu.clear_log();
    // Slots k+2 .. k+21 missed (20 frames), the frame of slot k+22 starts 300 us late.
    rig.mcu.stall_until(slot0 + 20u * 33333u + 300u);
    std::vector<Event> ev;
    for (int i = 0; i < 200 && ev.size() < 12; ++i)
        if (auto e = rig.link->next_event(10); e && e->type != Event::Type::Boot) ev.push_back(*e);
    REQUIRE(ev.size() == 12);
    for (size_t i = 0; i < 8; ++i) {
        CHECK(ev[i].type == Event::Type::Flash);
        CHECK(ev[i].frame_counter == k + 2 + i);
        CHECK(ev[i].flags == (RFC_FLASH_SKIPPED | RFC_FLASH_LATE));
        CHECK(ev[i].exposure_start_ticks == slot0 + i * 33333u);
    }
    REQUIRE(ev[8].type == Event::Type::Unreported);
    CHECK(ev[8].frame_counter == k + 10);
    CHECK(ev[8].frames_unreported == 12);
    CHECK(ev[8].at_ticks == slot0 + 8u * 33333u); // the first unreported frame's grid slot
    CHECK(ev[8].frames_missing_before == 0);
    CHECK(ev[9].type == Event::Type::Flash);
    CHECK(ev[9].frame_counter == k + 22);
    CHECK(ev[9].flags == RFC_FLASH_LATE);
    CHECK(ev[9].late_ticks == 300);
    CHECK(ev[9].frames_missing_before == 0);
    CHECK(ev[9].slot == (before[0].slot + 20u) % 2); // alternation counts the unreported frames
    CHECK(ev[10].frame_counter == k + 23);
    CHECK(ev[10].flags == 0);
    CHECK(ev[10].exposure_start_ticks == slot0 + 21u * 33333u); // back on the grid
    // The frames in the range really had no trigger and no light.
    for (const auto& ch : rig.mcu.log()) {
        if (ch.at_ticks >= slot0 + 20u * 33333u) break;
        CHECK_FALSE(ch.trigger);
        CHECK(ch.lit_mask == 0);
    }
    CHECK(rig.link->stats().frames_unreported == 12);
    CHECK(rig.link->stats().frames_missing == 0); // before the fix: 12, with no event naming them
    CHECK(rig.link->stats().events_lost == 0);
}

TEST_CASE("a stall of exactly RFC_MAX_SKIP_EVENTS + 1 frames: one frame unreported, a stall of 8: none") {
    for (uint32_t missed : {8u, 9u}) {
        CAPTURE(missed);
        SimRig rig;
        rig.configure(fps30());
        REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
        auto before = rig.collect(Event::Type::Flash, 1, 200);
        REQUIRE(before.size() == 1);
        const uint64_t slot0 = before[0].exposure_start_ticks + 33333u;
        rig.mcu.advance_to(slot0 - 100);
        rig.mcu.stall_until(slot0 + missed * 33333u + 10u);
        (void)rig.collect(Event::Type::Flash, missed + 3, 500);
        CHECK(rig.link->stats().frames_unreported == missed - 8u);
        CHECK(rig.link->stats().frames_missing == 0);
    }
}

TEST_CASE("link: UNREPORTED ranges keep frame-counter continuity, a lost one is a gap, an empty one is ignored") {
    // The MCU's side scripted: events as the firmware frames them.
    std::vector<uint8_t> wire;
    uint8_t seq = 0;
    auto put = [&](uint8_t type, const std::vector<uint8_t>& p) {
        uint8_t w[RFC_WIRE_MAX];
        size_t n = rfc_frame_encode(type, seq++, p.data(), p.size(), w, sizeof w);
        REQUIRE(n > 0);
        wire.insert(wire.end(), w, w + n);
    };
    auto flash = [&](uint32_t fc) {
        std::vector<uint8_t> p(RFC_FLASH_LEN, 0);
        rfc_put_u32(p.data(), fc);
        put(RFC_EVT_FLASH, p);
    };
    auto unreported = [&](uint32_t first, uint32_t count, uint64_t t) {
        std::vector<uint8_t> p(RFC_UNREPORTED_LEN, 0);
        rfc_put_u32(p.data(), first);
        rfc_put_u32(p.data() + 4, count);
        rfc_put_u64(p.data() + 8, t);
        put(RFC_EVT_UNREPORTED, p);
    };
    flash(100);
    unreported(101, 5, 123456789012ull); // 101..105
    flash(106);
    unreported(107, 0, 0);               // names nothing: ignored, not a gap either
    flash(107);
    unreported(110, 3, 0);               // 108, 109 missing before it
    flash(113);
    seq++;                               // an event lost here (an UNREPORTED for 114..119, say)
    flash(120);

    class Script final : public mculink::Transport {
    public:
        explicit Script(std::vector<uint8_t> b) : b_(std::move(b)) {}
        int write(std::span<const uint8_t>) override { return 0; }
        int read(std::span<uint8_t> buf, int timeout_ms) override {
            now_ += static_cast<uint64_t>(timeout_ms > 0 ? timeout_ms : 1) * 1'000'000u;
            size_t n = std::min(buf.size(), b_.size() - pos_);
            std::copy_n(b_.begin() + static_cast<std::ptrdiff_t>(pos_), n, buf.begin());
            pos_ += n;
            return static_cast<int>(n);
        }
        int reopen() override { return 0; }
        uint64_t now_ns() const override { return now_; }

    private:
        std::vector<uint8_t> b_;
        size_t pos_ = 0;
        uint64_t now_ = 0;
    };
    mculink::McuLink link(std::make_unique<Script>(wire));
    std::vector<Event> ev;
    while (auto e = link.next_event(10)) ev.push_back(*e);
    REQUIRE(ev.size() == 7);
    CHECK(ev[1].type == Event::Type::Unreported);
    CHECK(ev[1].frame_counter == 101);
    CHECK(ev[1].frames_unreported == 5);
    CHECK(ev[1].at_ticks == 123456789012ull);
    CHECK(ev[2].frames_missing_before == 0);
    CHECK(ev[3].frames_missing_before == 0);
    CHECK(ev[4].type == Event::Type::Unreported);
    CHECK(ev[4].frames_missing_before == 2);
    CHECK(ev[5].frames_missing_before == 0);
    CHECK(ev[6].frames_missing_before == 6);
    CHECK(ev[6].events_lost_before == 1);
    const auto& st = link.stats();
    CHECK(st.frames_unreported == 8);
    CHECK(st.frames_missing == 8);
    CHECK(st.events_lost == 1);
}

TEST_CASE("STOP with a payload while running: outputs stop, ACK LENGTH, CLEAR_FAULT with one keeps the fault") {
    SimRig rig;
    rig.configure(fps30(), 200);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    REQUIRE(rig.collect(Event::Type::Flash, 2, 200).size() == 2);
    auto raw = [&](uint8_t type, uint8_t seq, std::vector<uint8_t> payload) {
        uint8_t w[RFC_WIRE_MAX];
        const size_t n = rfc_frame_encode(type, seq, payload.data(), payload.size(), w, sizeof w);
        rig.mcu.host_write({w, n});
        rfc_decoder d;
        rfc_decoder_init(&d);
        rfc_frame f{};
        uint8_t status = 0xFF;
        for (uint8_t b : rig.mcu.host_read())
            if (rfc_decoder_feed(&d, b, &f) && f.type == RFC_MSG_ACK && f.seq == seq) status = f.payload[0];
        return status;
    };
    rig.mcu.advance_us(33333 + 1000 + 100); // inside a flash window
    CHECK(rig.mcu.core().trigger_mode == RFC_TRIG_MASTER);
    CHECK(raw(RFC_CMD_STOP, 200, {0x00}) == RFC_E_LENGTH);
    CHECK(rig.mcu.core().trigger_mode == RFC_TRIG_IDLE);
    CHECK(rig.mcu.lit_mask() == 0);
    CHECK_FALSE(rig.mcu.trigger());
    rig.mcu.core().fault = RFC_FAULT_HOST_SILENT;
    CHECK(raw(RFC_CMD_CLEAR_FAULT, 201, {0x01, 0x02}) == RFC_E_LENGTH);
    CHECK(rig.mcu.core().fault == RFC_FAULT_HOST_SILENT);
}

TEST_CASE("outputs: each frame lights each channel for duty x window, inside the exposure") {
    SimRig rig(10'000'000); // 100 ns ticks
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    auto ev = rig.collect(Event::Type::Flash, 6, 1000);
    REQUIRE(ev.size() == 6);
    const uint64_t window = 5000u * 10u;
    for (const auto& e : ev) {
        const auto duty = e.slot == 0 ? mcutest::pattern_h() : mcutest::pattern_hbar();
        uint64_t t0 = e.exposure_start_ticks;
        auto inside = rig.mcu.lit_ticks_between(t0, t0 + 100'000u); // the 10 ms exposure
        auto frame = rig.mcu.lit_ticks_between(t0, t0 + 333'330u);   // the whole frame
        for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
            double ideal = static_cast<double>(duty[c]) * static_cast<double>(window) / 4095.0;
            CHECK(std::abs(static_cast<double>(inside[c]) - ideal) <= 1.0);
            CHECK(frame[c] == inside[c]); // nothing outside the exposure
        }
    }
    // Trigger pulses: asserted for exactly the exposure.
    const auto& log = rig.mcu.log();
    int pulses = 0;
    for (size_t i = 1; i < log.size(); ++i) {
        if (!log[i - 1].trigger && log[i].trigger) {
            for (size_t j = i + 1; j < log.size(); ++j)
                if (!log[j].trigger) {
                    CHECK(log[j].at_ticks - log[i].at_ticks == 100'000u);
                    ++pulses;
                    break;
                }
        }
    }
    CHECK(pulses >= 5);
}

TEST_CASE("safety: a silent host turns the LEDs off and latches a fault") {
    SimRig rig;
    rig.configure(fps30(), 200);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    uint64_t start = rig.mcu.now_ticks();
    auto fault = rig.collect(Event::Type::Fault, 1, 1000);
    REQUIRE(fault.size() == 1);
    CHECK(fault[0].fault == RFC_FAULT_HOST_SILENT);
    CHECK(fault[0].leds_off);
    CHECK(fault[0].at_ticks - start > 200'000u);
    CHECK(fault[0].at_ticks - start <= 200'001u + 1000u);
    CHECK(rig.mcu.lit_mask() == 0);
    CHECK_FALSE(rig.mcu.trigger());
    // No light afterwards, and no restart until the fault is cleared.
    auto later = rig.collect(Event::Type::Flash, 1, 300);
    CHECK(later.empty());
    CHECK(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == -EPERM);
    mculink::Status st;
    REQUIRE(rig.link->get_status(&st) == 0);
    CHECK(st.fault == RFC_FAULT_HOST_SILENT);
    CHECK_FALSE(st.leds_on);
    REQUIRE(rig.link->clear_fault() == 0);
    CHECK(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
}

TEST_CASE("safety: keepalives hold the link open past the timeout") {
    SimRig rig;
    rig.configure(fps30(), 100);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    size_t flashes = 0;
    for (int i = 0; i < 20; ++i) { // 1 s with a ping every 50 ms
        uint64_t end = rig.transport->now_ns() + 50'000'000u;
        while (rig.transport->now_ns() < end) {
            auto e = rig.link->next_event(5);
            if (e && e->type != Event::Type::Boot) {
                CHECK(e->type == Event::Type::Flash);
                ++flashes;
            }
        }
        REQUIRE(rig.link->ping() == 0);
    }
    CHECK(flashes >= 29);
}

TEST_CASE("follower mode: strobe starts the flash, an early strobe clips it") {
    SimRig rig;
    auto t = fps30();
    t.flash_delay_us = 0;
    rig.configure(t);
    REQUIRE(rig.link->set_mode(TriggerMode::Follower, SelectMode::Command, 1) == 0);
    rig.mcu.advance_us(1000);
    uint64_t edge = rig.mcu.now_ticks();
    rig.mcu.strobe();
    CHECK(rig.mcu.lit_mask() != 0);
    rig.mcu.advance_us(2000); // 2 ms into the 5 ms window
    rig.mcu.strobe();         // early next frame
    rig.mcu.advance_us(10000);
    auto ev = rig.collect(Event::Type::Flash, 2, 100);
    REQUIRE(ev.size() == 2);
    CHECK(ev[0].exposure_start_ticks == edge);
    CHECK(ev[0].slot == 1);
    CHECK((ev[0].flags & RFC_FLASH_FOLLOWER) != 0);
    CHECK((ev[0].flags & RFC_FLASH_CLIPPED) != 0);
    CHECK(ev[0].flash_lit_ticks == 2000);
    CHECK((ev[1].flags & RFC_FLASH_CLIPPED) == 0);
    CHECK(ev[1].flash_lit_ticks == 5000);
    CHECK_FALSE(rig.mcu.trigger()); // the follower never drives the trigger
}

TEST_CASE("pattern select by GPIO input and by command") {
    SimRig rig;
    rig.configure(fps30());
    rig.mcu.set_pattern_select(true);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Gpio, 0) == 0);
    auto ev = rig.collect(Event::Type::Flash, 3, 200);
    REQUIRE(ev.size() == 3);
    for (const auto& e : ev) CHECK(e.slot == 1);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Command, 0) == 0);
    ev = rig.collect(Event::Type::Flash, 2, 200);
    REQUIRE(ev.size() == 2);
    CHECK(ev[1].slot == 0);
    REQUIRE(rig.link->select_pattern(1) == 0);
    (void)rig.collect(Event::Type::Flash, 1, 100); // may have been decided before the command
    ev = rig.collect(Event::Type::Flash, 2, 200);
    REQUIRE(ev.size() == 2);
    CHECK(ev[0].slot == 1);
    CHECK(ev[1].slot == 1);
}

TEST_CASE("continuous PWM: duty ratio over many periods") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Continuous, SelectMode::Command, 0) == 0);
    rig.mcu.advance_us(10'000);
    uint64_t t0 = rig.mcu.now_ticks();
    rig.mcu.advance_us(100'000); // 100 periods of 1 ms
    auto on = rig.mcu.lit_ticks_between(t0, t0 + 100'000u);
    const auto duty = mcutest::pattern_h();
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
        double ideal = duty[c] * 100'000.0 / 4095.0;
        CHECK(std::abs(static_cast<double>(on[c]) - ideal) <= 100.0 * 0.5 + 1.0);
    }
    REQUIRE(rig.link->stop() == 0);
    CHECK(rig.mcu.lit_mask() == 0);
}

TEST_CASE("uploads over the limits are refused and the old pattern stays") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_limits(3000, 40000) == 0);
    auto hot = mcutest::pattern_h();
    hot[11] = 3001;
    CHECK(rig.link->set_pattern(0, hot) == -EINVAL);
    CHECK(rig.link->refusal().status == RFC_E_CHANNEL_LIMIT);
    CHECK(rig.link->refusal().detail == 11);
    mculink::Duties bright{};
    bright.fill(2000); // 48000 in total
    CHECK(rig.link->set_pattern(0, bright) == -EINVAL);
    CHECK(rig.link->refusal().status == RFC_E_TOTAL_LIMIT);
    CHECK(rig.mcu.core().pattern[0].duty[11] == mcutest::pattern_h()[11]);
    CHECK(rig.link->set_limits(5000, 10) == -EINVAL); // above the hard ceiling
}

TEST_CASE("timing is validated and frozen while running") {
    SimRig rig;
    rig.configure(fps30());
    auto t = fps30();
    t.flash_window_us = 9500; // delay 1000 + 9500 > exposure 10000
    CHECK(rig.link->set_timing(t) == -EINVAL);
    CHECK(rig.link->refusal().detail == 3);
    t = fps30();
    t.exposure_us = 33300;
    CHECK(rig.link->set_timing(t) == -EINVAL);
    CHECK(rig.link->refusal().detail == 1);
    t = fps30();
    t.frame_period_us = 999;
    CHECK(rig.link->set_timing(t) == -EINVAL);
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    CHECK(rig.link->set_timing(fps30()) == -EBUSY);
    CHECK(rig.link->set_mode(static_cast<TriggerMode>(9), SelectMode::Alternate, 0) == -EINVAL);
}

TEST_CASE("a lost reply is retransmitted and the command runs once") {
    SimRig rig;
    rig.configure(fps30());
    int drop = 1;
    rig.transport->set_mcu_to_host_filter([&](std::vector<uint8_t>& b) {
        if (drop > 0) {
            b.clear();
            --drop;
        }
    });
    REQUIRE(rig.link->ping() == 0);
    CHECK(rig.link->stats().retransmits == 1);
    mculink::Status st;
    REQUIRE(rig.link->get_status(&st) == 0);
    CHECK(st.duplicates == 1);
}

TEST_CASE("corrupted commands are counted by the MCU and recovered by retransmission") {
    SimRig rig;
    rig.configure(fps30());
    int corrupt = 2;
    rig.transport->set_host_to_mcu_filter([&](std::vector<uint8_t>& b) {
        if (corrupt > 0 && b.size() > 4) {
            b[3] ^= 0x10;
            --corrupt;
        }
    });
    REQUIRE(rig.link->ping() == 0);
    CHECK(rig.link->stats().retransmits == 2);
    mculink::Status st;
    REQUIRE(rig.link->get_status(&st) == 0);
    CHECK(st.crc_errors + st.frame_errors == 2);
}

TEST_CASE("random bytes into the MCU: no crash, counted, still answering") {
    SimRig rig;
    std::vector<uint8_t> junk(50000);
    uint32_t x = 12345;
    for (auto& b : junk) {
        x = x * 1103515245u + 12345u;
        b = static_cast<uint8_t>(x >> 16);
    }
    rig.mcu.host_write(junk);
    (void)rig.mcu.host_read();
    mculink::Status st;
    REQUIRE(rig.link->get_status(&st) == 0);
    CHECK(st.crc_errors + st.frame_errors + st.overflows > 0);
    CHECK(rig.mcu.lit_mask() == 0);
    CHECK(rig.link->identify() == 0);
}

TEST_CASE("lost events are seen as gaps in the sequence and the frame counter") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    (void)rig.collect(Event::Type::Flash, 3, 500);
    int flash_frames = 0;
    rig.transport->set_mcu_to_host_filter([&](std::vector<uint8_t>& b) {
        // Each read delivers whole frames here; drop the 2nd flash report entirely.
        if (++flash_frames == 2) b.clear();
    });
    auto ev = rig.collect(Event::Type::Flash, 4, 500);
    REQUIRE(ev.size() == 4);
    CHECK(rig.link->stats().events_lost == 1);
    CHECK(rig.link->stats().frames_missing == 1);
    int with_gap = 0;
    for (const auto& e : ev) with_gap += e.frames_missing_before == 1 && e.events_lost_before == 1;
    CHECK(with_gap == 1);
}

TEST_CASE("after an MCU reset the link restores configuration and mode") {
    SimRig rig;
    rig.configure(fps30());
    REQUIRE(rig.link->set_mode(TriggerMode::Master, SelectMode::Alternate, 0) == 0);
    REQUIRE(rig.collect(Event::Type::Flash, 3, 500).size() == 3);
    rig.mcu.reset(RFC_RESET_WATCHDOG);
    CHECK(rig.mcu.lit_mask() == 0);
    CHECK(rig.mcu.core().patterns_valid == 0);
    auto boot = rig.collect(Event::Type::Boot, 1, 100);
    REQUIRE(boot.size() == 1);
    CHECK(boot[0].reset_cause == RFC_RESET_WATCHDOG);
    auto ev = rig.collect(Event::Type::Flash, 3, 500);
    REQUIRE(ev.size() == 3);
    CHECK(rig.link->stats().resets_seen == 1);
    CHECK(rig.link->stats().restores == 1);
    CHECK(rig.mcu.core().patterns_valid == 3);
    CHECK(rig.link->stats().events_lost == 0); // the reset restarts the sequence: not a gap
}

namespace {

// Answers IDENTIFY with a foreign protocol hash.
class ForeignMcu final : public mculink::Transport {
public:
    int write(std::span<const uint8_t> bytes) override {
        rfc_decoder d;
        rfc_decoder_init(&d);
        rfc_frame f;
        for (uint8_t b : bytes)
            if (rfc_decoder_feed(&d, b, &f) && f.type == RFC_CMD_IDENTIFY) {
                uint8_t p[RFC_IDENTIFY_REPLY_LEN] = {};
                rfc_put_u16(p, RFC_PROTO_VERSION);
                rfc_put_u32(p + 2, rfc_proto_hash() ^ 1u);
                rfc_put_u32(p + 10, 1000000);
                out_.resize(RFC_WIRE_MAX);
                out_.resize(rfc_frame_encode(RFC_MSG_IDENTIFY_REPLY, f.seq, p, sizeof p,
                                             out_.data(), out_.size()));
            }
        return 0;
    }
    int read(std::span<uint8_t> buffer, int) override {
        size_t n = std::min(buffer.size(), out_.size());
        std::copy_n(out_.begin(), n, buffer.begin());
        out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(n));
        now_ += 1'000'000;
        return static_cast<int>(n);
    }
    int reopen() override { return 0; }
    uint64_t now_ns() const override { return now_; }

private:
    std::vector<uint8_t> out_;
    uint64_t now_ = 0;
};

} // namespace

TEST_CASE("a protocol hash mismatch is a clear error") {
    mculink::McuLink link(std::make_unique<ForeignMcu>());
    CHECK(link.identify() == -EPROTO);
    CHECK(link.error().find("protocol mismatch") != std::string::npos);
}

TEST_CASE("serial port: a missing path is a clear error, a pty carries bytes both ways") {
    mculink::SerialPort missing;
    CHECK(missing.open("/dev/rfcam-no-such-port", 115200) == -ENOENT);
    CHECK(missing.error().find("does not exist") != std::string::npos);

    int master = ::posix_openpt(O_RDWR | O_NOCTTY);
    REQUIRE(master >= 0);
    REQUIRE(::grantpt(master) == 0);
    REQUIRE(::unlockpt(master) == 0);
    std::string slave = ::ptsname(master);
    mculink::SerialPort port;
    REQUIRE(port.open(slave, 1000000) == 0);
    const uint8_t out[] = {0x00, 0x11, 0x0A, 0x0D, 0xFF}; // raw: no newline or XON mangling
    REQUIRE(port.write(out) == 0);
    uint8_t got[8] = {};
    ssize_t n = 0;
    for (int i = 0; i < 100 && n < 5; ++i) {
        ssize_t r = ::read(master, got + n, sizeof got - static_cast<size_t>(n));
        if (r > 0) n += r;
    }
    REQUIRE(n == 5);
    CHECK(std::memcmp(got, out, 5) == 0);
    REQUIRE(::write(master, "\x13\x00\x7f", 3) == 3);
    uint8_t in[8] = {};
    int m = port.read(in, 500);
    REQUIRE(m == 3);
    CHECK(in[0] == 0x13);
    CHECK(in[1] == 0x00);
    CHECK(in[2] == 0x7F);
    CHECK(port.read(in, 10) == 0); // timeout, nothing more
    // A rate without a B-constant goes through termios2; a pty accepts it.
    // qemu-aarch64 (the arm64 build's tests) does not emulate the termios2
    // ioctls and answers ENOSYS, which the port reports as it is.
    const int rc = port.open(slave, 250000);
    if (rc == -ENOSYS) {
        MESSAGE("termios2 (TCSETS2) is not implemented here (qemu-user): the custom rate is not checked");
    } else {
        CHECK(rc == 0);
    }
    port.close();
    ::close(master);
}

namespace {

// A transport nobody answers on: writes vanish, reads time out (on a virtual clock).
class SilentTransport final : public mculink::Transport {
public:
    int write(std::span<const uint8_t>) override { return 0; }
    int read(std::span<uint8_t>, int timeout_ms) override {
        now_ += static_cast<uint64_t>(timeout_ms > 0 ? timeout_ms : 1) * 1'000'000u;
        return 0;
    }
    int reopen() override { return 0; }
    uint64_t now_ns() const override { return now_; }

private:
    uint64_t now_ = 1'000'000'000u;
};

} // namespace

TEST_CASE("link: a command with no reply names its type in hex (0x0B, not 0x11)") {
    CHECK(mculink::hex_byte(RFC_CMD_STOP) == "0x0B");
    CHECK(mculink::hex_byte(0x80) == "0x80");
    mculink::McuLink::Options o;
    o.retries = 1;
    o.reply_timeout_ms = 5;
    mculink::McuLink link(std::make_unique<SilentTransport>(), o);
    CHECK(link.stop() == -ETIMEDOUT);
    CHECK(link.error() == "no reply to command 0x0B after 2 tries");
    CHECK(link.set_safety(1000) == -ETIMEDOUT);
    CHECK(link.error() == "no reply to command 0x09 after 2 tries");
}
