// SPDX-License-Identifier: MIT
// MCU framing (COBS + CRC-16), both directions: any byte stream fed to the
// streaming decoder yields only well-formed frames that re-encode to a wire
// form decoding to the same frame; and the first bytes taken as a payload
// round-trip through encode and decode exactly.
#include "fuzz_check.hpp"
#include "rfc_frame.h"

#include <cstdint>
#include <cstring>

namespace {

/// Feeds a wire form to a fresh decoder; the frames it completed (the last in `out`).
int decode_alone(const std::uint8_t* wire, std::size_t n, rfc_frame& out) {
    rfc_decoder d;
    rfc_decoder_init(&d);
    int got = 0;
    for (std::size_t k = 0; k < n; ++k) got += rfc_decoder_feed(&d, wire[k], &out);
    return got;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    rfc_decoder d;
    rfc_decoder_init(&d);
    rfc_frame f;
    std::uint8_t wire[RFC_WIRE_MAX];
    std::size_t frames = 0;
    for (std::size_t i = 0; i < size; ++i) {
        if (!rfc_decoder_feed(&d, data[i], &f)) continue;
        ++frames;
        FUZZ_CHECK(f.len <= RFC_MAX_PAYLOAD);
        const std::size_t n = rfc_frame_encode(f.type, f.seq, f.payload, f.len, wire, sizeof wire);
        FUZZ_CHECK(n > 0);
        rfc_frame g;
        FUZZ_CHECK(decode_alone(wire, n, g) == 1);
        FUZZ_CHECK(g.type == f.type && g.seq == f.seq && g.len == f.len);
        FUZZ_CHECK(std::memcmp(g.payload, f.payload, f.len) == 0);
    }
    const rfc_link_stats& s = d.stats;
    FUZZ_CHECK(s.frames_ok == frames);
    // Encode direction: type, seq and up to RFC_MAX_PAYLOAD payload bytes.
    if (size >= 2) {
        const std::size_t len = size - 2 > RFC_MAX_PAYLOAD ? RFC_MAX_PAYLOAD : size - 2;
        const std::size_t n = rfc_frame_encode(data[0], data[1], data + 2, len, wire, sizeof wire);
        FUZZ_CHECK(n > 0);
        FUZZ_CHECK(wire[0] == 0 && wire[n - 1] == 0);
        for (std::size_t k = 1; k + 1 < n; ++k) FUZZ_CHECK(wire[k] != 0); // COBS: no delimiter inside
        rfc_frame g;
        FUZZ_CHECK(decode_alone(wire, n, g) == 1);
        FUZZ_CHECK(g.type == data[0] && g.seq == data[1] && g.len == len);
        FUZZ_CHECK(std::memcmp(g.payload, data + 2, len) == 0);
    }
    return 0;
}
