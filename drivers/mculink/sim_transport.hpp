// SPDX-License-Identifier: MIT
// Transport to an in-process simulated MCU (mcu/host SimMcu) on its virtual clock.
#pragma once

#include "transport.hpp"

#include <host/rfc_sim.hpp>

#include <functional>
#include <vector>

namespace rfcam::mculink {

// Reading waits in virtual time: the simulated MCU runs forward until it has sent something or
// the timeout has passed, so a whole session is deterministic and takes no wall time.
class SimTransport final : public Transport {
public:
    // Each direction may pass through a filter that drops, corrupts or injects bytes.
    using Filter = std::function<void(std::vector<uint8_t>&)>;

    explicit SimTransport(mcu::SimMcu& mcu) : mcu_(mcu) {}

    void set_host_to_mcu_filter(Filter f) { to_mcu_ = std::move(f); }
    void set_mcu_to_host_filter(Filter f) { to_host_ = std::move(f); }
    // Virtual-time step while waiting (smaller = finer interleaving, slower tests).
    void set_step_us(uint32_t us) { step_us_ = us; }

    int write(std::span<const uint8_t> bytes) override;
    int read(std::span<uint8_t> buffer, int timeout_ms) override;
    int reopen() override { return 0; }
    uint64_t now_ns() const override;

    mcu::SimMcu& mcu() { return mcu_; }

private:
    mcu::SimMcu& mcu_;
    Filter to_mcu_, to_host_;
    uint32_t step_us_ = 200;
    std::vector<uint8_t> pending_;
};

} // namespace rfcam::mculink
