// SPDX-License-Identifier: MIT
// Host HAL: runs the firmware core on a virtual clock, for tests and the virtual rig.
#include "rfc_sim.hpp"

#include "../core/rfc_hal.h"

#include <algorithm>

extern "C" {
void rfc_hal_outputs(void* user, uint32_t set_mask, uint32_t clear_mask) {
    static_cast<rfcam::mcu::SimMcu*>(user)->hal_outputs(set_mask, clear_mask);
}
void rfc_hal_trigger(void* user, bool asserted) {
    static_cast<rfcam::mcu::SimMcu*>(user)->hal_trigger(asserted);
}
bool rfc_hal_pattern_select(void* user) {
    return static_cast<rfcam::mcu::SimMcu*>(user)->hal_pattern_select();
}
// One thread drives a SimMcu, so the timing and main contexts never overlap: nothing to mask.
uint32_t rfc_hal_irq_save(void) { return 0; }
void rfc_hal_irq_restore(uint32_t) {}
}

namespace rfcam::mcu {

SimMcu::SimMcu(uint32_t tick_hz, std::string name)
    : tick_hz_(tick_hz), name_(std::move(name)), core_(std::make_unique<rfc_core>()) {
    reset(RFC_RESET_POWER);
}

void SimMcu::reset(uint8_t reset_cause) {
    rfc_board_info info{};
    info.name = name_.c_str();
    info.tick_hz = tick_hz_;
    info.flags = RFC_BOARD_HOST_SIM;
    info.reset_cause = reset_cause;
    info.fw_major = RFCAM_MCU_FW_MAJOR;
    info.fw_minor = RFCAM_MCU_FW_MINOR;
    info.fw_patch = RFCAM_MCU_FW_PATCH;
    rfc_core_init(core_.get(), &info, this, now_ticks_);
    rfc_core_poll(core_.get());
}

void SimMcu::advance_to(uint64_t t_ticks) {
    for (;;) {
        rfc_core_poll(core_.get());
        uint64_t d = rfc_core_next_deadline(core_.get());
        if (d > t_ticks) break;
        now_ticks_ = std::max(now_ticks_, d);
        rfc_core_run_due(core_.get(), now_ticks_);
    }
    now_ticks_ = std::max(now_ticks_, t_ticks);
    rfc_core_poll(core_.get());
}

void SimMcu::stall_until(uint64_t t_ticks) {
    now_ticks_ = std::max(now_ticks_, t_ticks);
    rfc_core_run_due(core_.get(), now_ticks_);
    rfc_core_poll(core_.get());
}

void SimMcu::host_write(std::span<const uint8_t> bytes) {
    rfc_core_rx(core_.get(), bytes.data(), bytes.size(), now_ticks_);
    rfc_core_run_due(core_.get(), now_ticks_);
    rfc_core_poll(core_.get());
}

std::vector<uint8_t> SimMcu::host_read() {
    rfc_core_poll(core_.get());
    uint8_t buf[256];
    for (;;) {
        size_t n = rfc_core_tx_take(core_.get(), buf, sizeof buf);
        if (n == 0) break;
        tx_.insert(tx_.end(), buf, buf + n);
        rfc_core_poll(core_.get()); // events held back by a full TX buffer
    }
    std::vector<uint8_t> out;
    out.swap(tx_);
    return out;
}

void SimMcu::strobe() {
    rfc_core_on_strobe(core_.get(), now_ticks_, now_ticks_);
    rfc_core_poll(core_.get());
}

void SimMcu::record() {
    if (!log_.empty() && log_.back().at_ticks == now_ticks_) {
        log_.back().lit_mask = lit_mask_;
        log_.back().trigger = trigger_;
        return;
    }
    log_.push_back({now_ticks_, lit_mask_, trigger_});
}

void SimMcu::hal_outputs(uint32_t set_mask, uint32_t clear_mask) {
    uint32_t next = (lit_mask_ | set_mask) & ~clear_mask;
    if (next == lit_mask_ && !log_.empty()) return;
    lit_mask_ = next;
    record();
}

void SimMcu::hal_trigger(bool asserted) {
    if (asserted == trigger_ && !log_.empty()) return;
    trigger_ = asserted;
    record();
}

std::array<uint64_t, RFC_CHANNELS> SimMcu::lit_ticks_between(uint64_t t0, uint64_t t1) const {
    std::array<uint64_t, RFC_CHANNELS> on{};
    uint32_t state = 0;
    uint64_t since = t0;
    auto accumulate = [&](uint64_t until) {
        if (until <= since) return;
        for (unsigned c = 0; c < RFC_CHANNELS; ++c)
            if (state & (1u << c)) on[c] += until - since;
        since = until;
    };
    for (const auto& ch : log_) {
        if (ch.at_ticks >= t1) break;
        if (ch.at_ticks > t0) accumulate(ch.at_ticks);
        state = ch.lit_mask;
    }
    accumulate(t1);
    return on;
}

} // namespace rfcam::mcu
