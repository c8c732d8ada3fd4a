// SPDX-License-Identifier: MIT
// Host HAL: runs the firmware core on a virtual clock, for tests and the virtual rig.
#pragma once

#include "../core/rfc_core.h"

#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace rfcam::mcu {

// One change of the outputs, as the LEDs and the sensor trigger line would see it.
struct OutputChange {
    uint64_t at_ticks;
    uint32_t lit_mask; // channels on after the change
    bool trigger;      // trigger line asserted after the change
};

// A simulated LED controller: the portable core plus a HAL that records outputs. Time only
// moves when the owner advances it, so everything built on it is deterministic.
class SimMcu {
public:
    explicit SimMcu(uint32_t tick_hz = 1'000'000, std::string name = "host-sim");
    SimMcu(const SimMcu&) = delete;
    SimMcu& operator=(const SimMcu&) = delete;

    // Power cycle: the core starts over (outputs off, BOOT event); the clock keeps running.
    void reset(uint8_t reset_cause = RFC_RESET_SOFTWARE);

    uint32_t tick_hz() const { return tick_hz_; }
    uint64_t now_ticks() const { return now_ticks_; }
    uint64_t us_to_ticks(uint64_t us) const { return us * tick_hz_ / 1'000'000u; }
    // Runs every deadline up to t_ticks, in order, then sets the clock to t_ticks.
    void advance_to(uint64_t t_ticks);
    void advance_us(uint64_t us) { advance_to(now_ticks_ + us_to_ticks(us)); }
    // A stall: the clock jumps to t_ticks with nothing serviced, then everything due runs late,
    // as when the timing interrupt was held off.
    void stall_until(uint64_t t_ticks);
    // Deadline of the next scheduled core action (UINT64_MAX when nothing is scheduled).
    uint64_t next_deadline() const { return rfc_core_next_deadline(core_.get()); }

    // Link: bytes from the host arrive now; bytes the MCU sent are drained by host_read.
    void host_write(std::span<const uint8_t> bytes);
    std::vector<uint8_t> host_read();

    // Inputs.
    void set_pattern_select(bool level) { pattern_select_ = level; }
    void strobe(); // a strobe/VSYNC edge now (follower mode)

    // Outputs.
    uint32_t lit_mask() const { return lit_mask_; }
    bool trigger() const { return trigger_; }
    const std::vector<OutputChange>& log() const { return log_; }
    void clear_log() { log_.clear(); }
    // On-time of each channel inside [t0, t1), from the recorded output changes: what the
    // virtual rig integrates into an exposure.
    std::array<uint64_t, RFC_CHANNELS> lit_ticks_between(uint64_t t0, uint64_t t1) const;

    rfc_core& core() { return *core_; }
    const rfc_core& core() const { return *core_; }

    // HAL entry points (called by the core through the C HAL).
    void hal_outputs(uint32_t set_mask, uint32_t clear_mask);
    void hal_trigger(bool asserted);
    bool hal_pattern_select() const { return pattern_select_; }

private:
    void record();

    uint32_t tick_hz_;
    std::string name_;
    std::unique_ptr<rfc_core> core_;
    uint64_t now_ticks_ = 0;
    uint32_t lit_mask_ = 0;
    bool trigger_ = false;
    bool pattern_select_ = false;
    std::vector<OutputChange> log_;
    std::vector<uint8_t> tx_;
};

} // namespace rfcam::mcu
