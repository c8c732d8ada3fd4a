// SPDX-License-Identifier: MIT
// Byte transport under the MCU link: a serial port, or an in-process simulated MCU.
#pragma once

#include <cstdint>
#include <span>

namespace rfcam::mculink {

class Transport {
public:
    virtual ~Transport() = default;
    // Writes all bytes. 0 or a negative errno.
    virtual int write(std::span<const uint8_t> bytes) = 0;
    // Waits up to timeout_ms for bytes. Number read (0 on timeout) or a negative errno.
    virtual int read(std::span<uint8_t> buffer, int timeout_ms) = 0;
    // Closes and opens again (the device may have gone away, e.g. USB re-enumeration after an
    // MCU reset). 0 or a negative errno.
    virtual int reopen() = 0;
    // The clock the link's timeouts run on (CLOCK_BOOTTIME for real ports, virtual for sims).
    virtual uint64_t now_ns() const = 0;
};

} // namespace rfcam::mculink
