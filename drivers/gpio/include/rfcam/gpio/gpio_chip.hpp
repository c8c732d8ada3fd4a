// SPDX-License-Identifier: MIT
// GPIO lines behind a small interface: pattern-select output, strobe/trigger input with timestamped edges.
#pragma once

#include <cstdint>
#include <string>

namespace rfcam::gpio {

struct GpioEvent {
    unsigned line = 0;
    bool rising = true;
    std::uint64_t timestamp_ns = 0; // CLOCK_BOOTTIME
};

class GpioChip {
public:
    virtual ~GpioChip() = default;
    /// Claims `line` as an output at `initial`. 0 or a negative errno (error() says what).
    virtual int request_output(unsigned line, bool initial) = 0;
    virtual int set_value(unsigned line, bool value) = 0;
    /// Claims `line` as an input reporting both edges.
    virtual int request_events(unsigned line) = 0;
    /// Waits up to timeout_ms for an edge on any event line: 1 (out filled), 0 timeout, < 0 error.
    virtual int wait_event(GpioEvent& out, int timeout_ms) = 0;
    [[nodiscard]] virtual std::string describe() const = 0;
    [[nodiscard]] virtual const std::string& error() const = 0;
};

} // namespace rfcam::gpio
