// SPDX-License-Identifier: MIT
// Framing shared by firmware and host: CRC-16/CCITT, COBS, and a streaming decoder that resyncs.
#include "rfc_frame.h"

#include <string.h>

uint32_t rfc_proto_hash(void) {
    static const char spec[] = RFC_PROTO_SPEC;
    uint32_t h = 2166136261u;
    for (size_t i = 0; i + 1 < sizeof spec; ++i) {
        h ^= (uint8_t)spec[i];
        h *= 16777619u;
    }
    return h;
}

uint16_t rfc_crc16(const uint8_t* data, size_t len, uint16_t crc) {
    // Bitwise rather than table-driven: 70-byte frames at serial speed do not need the 512-byte
    // table, and flash is budgeted at 32 KiB.
    for (size_t i = 0; i < len; ++i) {
        uint32_t x = (uint32_t)crc ^ ((uint32_t)data[i] << 8);
        for (int b = 0; b < 8; ++b) x = (x & 0x8000u) ? ((x << 1) ^ 0x1021u) : (x << 1);
        crc = (uint16_t)x;
    }
    return crc;
}

size_t rfc_cobs_encode(const uint8_t* in, size_t len, uint8_t* out) {
    size_t code_at = 0, o = 1;
    uint8_t code = 1;
    for (size_t i = 0; i < len; ++i) {
        if (in[i] == 0) {
            out[code_at] = code;
            code_at = o++;
            code = 1;
        } else {
            out[o++] = in[i];
            if (++code == 0xFF) {
                out[code_at] = code;
                code_at = o++;
                code = 1;
            }
        }
    }
    out[code_at] = code;
    return o;
}

int rfc_cobs_decode(const uint8_t* in, size_t len, uint8_t* out) {
    size_t i = 0, o = 0;
    while (i < len) {
        uint8_t code = in[i++];
        if (code == 0) return -1;
        for (uint8_t k = 1; k < code; ++k) {
            if (i >= len || in[i] == 0) return -1;
            out[o++] = in[i++];
        }
        if (code != 0xFF && i < len) out[o++] = 0;
    }
    return (int)o;
}

size_t rfc_frame_encode(uint8_t type, uint8_t seq, const uint8_t* payload, size_t len, uint8_t* out,
                        size_t out_cap) {
    if (len > RFC_MAX_PAYLOAD || out_cap < RFC_WIRE_MAX) return 0;
    uint8_t raw[RFC_FRAME_MAX];
    raw[0] = (uint8_t)len;
    raw[1] = seq;
    raw[2] = type;
    if (len) memcpy(raw + RFC_HDR_LEN, payload, len);
    uint16_t crc = rfc_crc16(raw, RFC_HDR_LEN + len, RFC_CRC16_INIT);
    rfc_put_u16(raw + RFC_HDR_LEN + len, crc);
    out[0] = 0;
    size_t n = rfc_cobs_encode(raw, RFC_HDR_LEN + len + RFC_CRC_LEN, out + 1);
    out[1 + n] = 0;
    return n + 2;
}

void rfc_decoder_init(rfc_decoder* d) { memset(d, 0, sizeof *d); }

static bool finish(rfc_decoder* d, rfc_frame* out) {
    uint8_t raw[RFC_COBS_MAX];
    int n = rfc_cobs_decode(d->buf, d->n, raw);
    d->n = 0;
    if (n < 0) {
        d->stats.cobs_errors++;
        return false;
    }
    if ((size_t)n < RFC_HDR_LEN + RFC_CRC_LEN || (size_t)n != RFC_HDR_LEN + raw[0] + RFC_CRC_LEN ||
        raw[0] > RFC_MAX_PAYLOAD) {
        d->stats.length_errors++;
        return false;
    }
    size_t body = RFC_HDR_LEN + raw[0];
    uint16_t crc = rfc_crc16(raw, body, RFC_CRC16_INIT);
    if (crc != rfc_get_u16(raw + body)) {
        d->stats.crc_errors++;
        return false;
    }
    out->len = raw[0];
    out->seq = raw[1];
    out->type = raw[2];
    memcpy(out->payload, raw + RFC_HDR_LEN, raw[0]);
    out->crc = crc;
    d->stats.frames_ok++;
    return true;
}

bool rfc_decoder_feed(rfc_decoder* d, uint8_t byte, rfc_frame* out) {
    if (byte == 0) {
        if (d->overflow) {
            d->overflow = false; // the oversized block was counted when it overflowed
            d->n = 0;
            return false;
        }
        if (d->n == 0) return false; // back-to-back delimiters are idle fill, not errors
        return finish(d, out);
    }
    if (d->overflow) return false;
    if (d->n >= sizeof d->buf) {
        d->overflow = true;
        d->stats.overflows++;
        d->n = 0;
        return false;
    }
    d->buf[d->n++] = byte;
    return false;
}
