// SPDX-License-Identifier: MIT
// Framing shared by firmware and host: CRC-16/CCITT, COBS, and a streaming decoder that resyncs.
#pragma once

#include "rfc_proto.h"

#include <stdbool.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct rfc_frame {
    uint8_t type;
    uint8_t seq;
    uint8_t len;
    uint8_t payload[RFC_MAX_PAYLOAD];
    uint16_t crc; // the frame's CRC, kept so duplicates can be recognized cheaply
} rfc_frame;

// Error counters: every byte sequence that is not a valid frame lands in exactly one of them.
typedef struct rfc_link_stats {
    uint32_t frames_ok;
    uint32_t crc_errors;    // decoded but the CRC did not match
    uint32_t cobs_errors;   // not a valid COBS block
    uint32_t length_errors; // shorter than a header + CRC, or len field disagrees with size
    uint32_t overflows;     // longer than RFC_COBS_MAX before a delimiter: dropped
} rfc_link_stats;

typedef struct rfc_decoder {
    uint8_t buf[RFC_COBS_MAX];
    uint16_t n;
    bool overflow; // dropping bytes until the next delimiter
    rfc_link_stats stats;
} rfc_decoder;

// CRC-16/CCITT-FALSE: poly 0x1021, init 0xFFFF, no reflection, no final xor.
uint16_t rfc_crc16(const uint8_t* data, size_t len, uint16_t crc);
#define RFC_CRC16_INIT 0xFFFFu

// COBS: out needs len + len/254 + 1 bytes. Returns encoded length.
size_t rfc_cobs_encode(const uint8_t* in, size_t len, uint8_t* out);
// Decodes in place-safe (out may equal in). Returns decoded length, or -1 if malformed.
int rfc_cobs_decode(const uint8_t* in, size_t len, uint8_t* out);

// Writes 0x00 | COBS(len seq type payload crc) | 0x00 into out (capacity RFC_WIRE_MAX is always
// enough). Returns the number of bytes, or 0 if len > RFC_MAX_PAYLOAD or out_cap is too small.
size_t rfc_frame_encode(uint8_t type, uint8_t seq, const uint8_t* payload, size_t len, uint8_t* out,
                        size_t out_cap);

void rfc_decoder_init(rfc_decoder* d);
// Feeds one byte. Returns true when it completed a valid frame, written to *out.
bool rfc_decoder_feed(rfc_decoder* d, uint8_t byte, rfc_frame* out);

#ifdef __cplusplus
}
#endif
