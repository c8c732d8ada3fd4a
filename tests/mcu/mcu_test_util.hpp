// SPDX-License-Identifier: MIT
// Shared helpers for the MCU tests: patterns, a link to a simulated MCU, event collection.
#pragma once

#include <doctest/doctest.h>
#include <mcu_link.hpp>
#include <sim_transport.hpp>

#include <memory>
#include <vector>

namespace rfcam::mcutest {

using mculink::Duties;

// H: channel c at a duty that depends on c; H-bar: the ring rotated by half (4 LEDs).
inline Duties pattern_h() {
    Duties d{};
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) d[c] = static_cast<uint16_t>((c * 577u) % 3000u);
    return d;
}
inline Duties pattern_hbar() {
    Duties h = pattern_h(), d{};
    for (unsigned c = 0; c < RFC_CHANNELS; ++c) d[c] = h[(c + 12u) % RFC_CHANNELS];
    return d;
}

struct SimRig {
    mcu::SimMcu mcu;
    mculink::SimTransport* transport;
    std::unique_ptr<mculink::McuLink> link;

    explicit SimRig(uint32_t tick_hz = 1'000'000) : mcu(tick_hz) {
        auto t = std::make_unique<mculink::SimTransport>(mcu);
        transport = t.get();
        link = std::make_unique<mculink::McuLink>(std::move(t));
    }

    // Identify, both patterns, timing; leaves the mode to the test.
    void configure(const mculink::Timing& timing, uint32_t host_timeout_ms = 60000) {
        REQUIRE(link->identify() == 0);
        REQUIRE(link->set_safety(host_timeout_ms) == 0);
        REQUIRE(link->set_timing(timing) == 0);
        REQUIRE(link->set_pattern(0, pattern_h()) == 0);
        REQUIRE(link->set_pattern(1, pattern_hbar()) == 0);
    }

    std::vector<mculink::Event> collect(mculink::Event::Type type, size_t count, int timeout_ms) {
        std::vector<mculink::Event> out;
        uint64_t end = transport->now_ns() + static_cast<uint64_t>(timeout_ms) * 1'000'000u;
        while (out.size() < count && transport->now_ns() < end) {
            auto e = link->next_event(10);
            if (e && e->type == type) out.push_back(*e);
        }
        return out;
    }
};

} // namespace rfcam::mcutest
