// SPDX-License-Identifier: MIT
// The firmware core's command handler, through the host HAL: the input is a
// script of link bytes, time steps, strobes, stalls and resets. Properties:
// every byte the MCU sends decodes into well-formed frames (no CRC, COBS or
// length error on the host's side); the LEDs are off while a fault is
// latched, after STOP until a later command, and after a reset.
#include "fuzz_check.hpp"
#include "host/rfc_sim.hpp"
#include "rfc_frame.h"

#include <cstdint>
#include <vector>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    rfcam::mcu::SimMcu mcu;
    rfc_decoder host;
    rfc_decoder_init(&host);
    rfc_frame f;
    std::uint8_t wire[RFC_WIRE_MAX];
    std::uint8_t seq = 0;
    bool stopped = false;
    auto drain = [&] {
        for (std::uint8_t b : mcu.host_read()) {
            if (rfc_decoder_feed(&host, b, &f)) FUZZ_CHECK(f.len <= RFC_MAX_PAYLOAD);
        }
        FUZZ_CHECK(host.stats.crc_errors == 0 && host.stats.cobs_errors == 0 && host.stats.length_errors == 0 &&
                   host.stats.overflows == 0);
    };
    auto leds_safe = [&] {
        if (mcu.core().fault != 0 || stopped) FUZZ_CHECK(mcu.lit_mask() == 0);
    };
    std::size_t i = 0;
    while (i < size) {
        const std::uint8_t op = data[i++];
        switch (op % 8) {
        case 0: case 1: case 2: { // a command frame: type, length, payload bytes from the input
            if (i + 2 > size) return 0;
            const std::uint8_t type = static_cast<std::uint8_t>(0x01 + data[i] % 0x0C); // IDENTIFY .. STOP (and one past)
            std::size_t len = data[i + 1] % (RFC_MAX_PAYLOAD + 1);
            i += 2;
            if (len > size - i) len = size - i;
            const std::size_t n = rfc_frame_encode(type, seq++, data + i, len, wire, sizeof wire);
            i += len;
            FUZZ_CHECK(n > 0);
            mcu.host_write({wire, n});
            stopped = type == RFC_CMD_STOP;
            break;
        }
        case 3: { // raw bytes on the link (garbage, partial frames)
            if (i >= size) return 0;
            std::size_t len = 1 + data[i++] % 32;
            if (len > size - i) len = size - i;
            mcu.host_write({data + i, len});
            i += len;
            break;
        }
        case 4: mcu.advance_us(1 + (op >> 3) * 250u); break;           // up to ~8 ms
        case 5: mcu.advance_us(100000u * (1 + (op >> 3) % 40)); break;   // 0.1 .. 4 s: host silence
        case 6: mcu.strobe(); break;
        default:
            if (op & 0x80) {
                mcu.reset();
                stopped = false;
                FUZZ_CHECK(mcu.lit_mask() == 0);
            } else {
                mcu.stall_until(mcu.now_ticks() + mcu.us_to_ticks(1000u * ((op >> 3) % 16)));
            }
            break;
        }
        drain();
        leds_safe();
    }
    return 0;
}
