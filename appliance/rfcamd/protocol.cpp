// SPDX-License-Identifier: MIT
// The rfcamd stream protocol: message header, requests, edge-frame payloads, codecs.
#include "protocol.hpp"

#include "image_io.hpp"

#include <cstring>

namespace rfcam::proto {

namespace {
void put16(std::vector<std::uint8_t>& o, std::uint16_t v) {
    o.push_back(static_cast<std::uint8_t>(v));
    o.push_back(static_cast<std::uint8_t>(v >> 8));
}
void put32(std::vector<std::uint8_t>& o, std::uint32_t v) {
    for (int i = 0; i < 4; ++i) o.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
void put64(std::vector<std::uint8_t>& o, std::uint64_t v) {
    for (int i = 0; i < 8; ++i) o.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}
std::uint16_t get16(const std::uint8_t* p) { return static_cast<std::uint16_t>(p[0] | (p[1] << 8)); }
std::uint32_t get32(const std::uint8_t* p) {
    return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
           (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
std::uint64_t get64(const std::uint8_t* p) {
    return static_cast<std::uint64_t>(get32(p)) | (static_cast<std::uint64_t>(get32(p + 4)) << 32);
}
} // namespace

void put_header(std::vector<std::uint8_t>& out, const Header& h) {
    put32(out, h.magic);
    put16(out, h.version);
    put16(out, h.type);
    put32(out, h.request_id);
    put32(out, h.payload_bytes);
}

Header get_header(const std::uint8_t* p) {
    Header h;
    h.magic = get32(p);
    h.version = get16(p + 4);
    h.type = get16(p + 6);
    h.request_id = get32(p + 8);
    h.payload_bytes = get32(p + 12);
    return h;
}

std::string parse_frame_options(std::span<const std::uint8_t> payload, FrameOptions& out) {
    out = FrameOptions{};
    if (payload.empty()) return {};
    if (payload.size() != 4) return "frame options are 4 bytes (got " + std::to_string(payload.size()) + ")";
    if (payload[0] > ENC_PNG) return "label encoding " + std::to_string(payload[0]) + " unknown (0 raw, 1 rle, 2 png)";
    if (payload[1] & ~(OPT_CONFIDENCE | OPT_M1)) return "unknown option flags " + std::to_string(payload[1]);
    if (payload[2] != ENC_RAW && payload[2] != ENC_PNG) return "M1 encoding must be 0 (raw) or 2 (png)";
    if (payload[3] != 0) return "reserved byte must be 0";
    out.label_encoding = payload[0];
    out.flags = payload[1];
    out.m1_encoding = payload[2];
    return {};
}

void put_frame_options(std::vector<std::uint8_t>& out, const FrameOptions& o) {
    out.push_back(o.label_encoding);
    out.push_back(o.flags);
    out.push_back(o.m1_encoding);
    out.push_back(0);
}

void put_frame_meta(std::vector<std::uint8_t>& out, const FrameMeta& m, std::uint32_t sections) {
    put32(out, kMetaBytes);
    put64(out, m.frame_id);
    put64(out, m.m1_sequence);
    put64(out, m.m2_sequence);
    put32(out, m.m1_mcu_counter);
    put32(out, m.m2_mcu_counter);
    put64(out, m.m1_timestamp_ns);
    put64(out, m.m2_timestamp_ns);
    out.push_back(m.newest);
    out.push_back(m.n_leds);
    put16(out, 0);
    put16(out, m.width);
    put16(out, m.height);
    put32(out, m.extraction_us);
    put64(out, m.published_ns);
    put64(out, m.dropped_frames);
    put32(out, m.skipped);
    put32(out, sections);
}

void put_section(std::vector<std::uint8_t>& out, std::uint8_t kind, std::uint8_t encoding,
                 std::span<const std::uint8_t> data) {
    out.push_back(kind);
    out.push_back(encoding);
    put16(out, 0);
    put32(out, static_cast<std::uint32_t>(data.size()));
    out.insert(out.end(), data.begin(), data.end());
}

std::string parse_edge_frame(std::span<const std::uint8_t> payload, FrameMeta& m, std::vector<Section>& sections) {
    sections.clear();
    if (payload.size() < 4) return "edge frame shorter than its meta_bytes field";
    const std::uint32_t meta_bytes = get32(payload.data());
    if (meta_bytes < kMetaBytes || meta_bytes > payload.size() - 4)
        return "edge frame meta_bytes " + std::to_string(meta_bytes) + " out of range";
    const std::uint8_t* p = payload.data() + 4;
    m.frame_id = get64(p);
    m.m1_sequence = get64(p + 8);
    m.m2_sequence = get64(p + 16);
    m.m1_mcu_counter = get32(p + 24);
    m.m2_mcu_counter = get32(p + 28);
    m.m1_timestamp_ns = get64(p + 32);
    m.m2_timestamp_ns = get64(p + 40);
    m.newest = p[48];
    m.n_leds = p[49];
    m.width = get16(p + 52);
    m.height = get16(p + 54);
    m.extraction_us = get32(p + 56);
    m.published_ns = get64(p + 60);
    m.dropped_frames = get64(p + 68);
    m.skipped = get32(p + 76);
    const std::uint32_t count = get32(p + 80);
    std::size_t off = 4 + meta_bytes;
    for (std::uint32_t i = 0; i < count; ++i) {
        if (payload.size() - off < 8) return "section " + std::to_string(i) + " header truncated";
        Section s;
        s.kind = payload[off];
        s.encoding = payload[off + 1];
        const std::uint32_t len = get32(payload.data() + off + 4);
        off += 8;
        if (payload.size() - off < len) return "section " + std::to_string(i) + " data truncated";
        s.data = payload.subspan(off, len);
        off += len;
        sections.push_back(s);
    }
    return {};
}

void rle_encode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out) {
    // Written through a pointer into a buffer of the worst-case size (every
    // pixel its own run: value + a 1-byte run), then cut to what was written.
    const std::size_t n = in.size();
    out.resize(2 * n + 16);
    std::uint8_t* o = out.data();
    std::size_t i = 0;
    while (i < n) {
        const std::uint8_t v = in[i];
        std::size_t j = i + 1;
        // Long runs (label maps are mostly 0) 8 bytes at a time, then byte by byte.
        const std::uint64_t vv = 0x0101010101010101ull * v;
        for (std::uint64_t w; j + 8 <= n; j += 8) {
            std::memcpy(&w, in.data() + j, 8);
            if (w != vv) break;
        }
        while (j < n && in[j] == v) ++j;
        std::uint64_t run = j - i;
        *o++ = v;
        do {
            const auto b = static_cast<std::uint8_t>(run & 0x7f);
            run >>= 7;
            *o++ = static_cast<std::uint8_t>(b | (run ? 0x80 : 0));
        } while (run);
        i = j;
    }
    out.resize(static_cast<std::size_t>(o - out.data()));
}

std::string rle_decode(std::span<const std::uint8_t> in, std::size_t expected, std::vector<std::uint8_t>& out) {
    out.clear();
    out.reserve(expected);
    std::size_t i = 0;
    while (i < in.size()) {
        const std::uint8_t v = in[i++];
        std::uint64_t run = 0;
        int shift = 0;
        for (;;) {
            if (i >= in.size() || shift > 35) return "rle: truncated or overlong run";
            const std::uint8_t b = in[i++];
            run |= static_cast<std::uint64_t>(b & 0x7f) << shift;
            shift += 7;
            if (!(b & 0x80)) break;
        }
        if (run == 0 || run > expected - out.size()) return "rle: run exceeds the frame";
        out.insert(out.end(), run, v);
    }
    if (out.size() != expected) return "rle: " + std::to_string(out.size()) + " pixels, expected " + std::to_string(expected);
    return {};
}

// Level 1: label maps are mostly zeros, the fast setting compresses them nearly as well.
std::string png_encode_gray(ConstByteView plane, std::vector<std::uint8_t>& out) {
    return encode_png_gray(plane, out, true);
}

std::string png_encode_rgb(const ColorImage& image, std::vector<std::uint8_t>& out) {
    return encode_png_rgb(image, out, true);
}

std::string png_decode_gray(std::span<const std::uint8_t> in, Plane<std::uint8_t>& out) {
    if (in.empty()) return "png: empty section";
    if (!decode_png_gray(in, out).empty()) return "png: cannot decode (" + std::to_string(in.size()) + " bytes)";
    return {};
}

std::string png_decode_rgb(std::span<const std::uint8_t> in, ColorImage& out) {
    if (in.empty()) return "png: empty section";
    if (!decode_png_rgb(in, out).empty()) return "png: cannot decode (" + std::to_string(in.size()) + " bytes)";
    return {};
}

namespace {
std::string check_size(const FrameMeta& meta) {
    if (meta.width == 0 || meta.height == 0)
        return "frame size " + std::to_string(meta.width) + "x" + std::to_string(meta.height) +
               " in the metadata (width and height must be at least 1)";
    // Checked before any decoding: 100 bytes claiming 65535x65535 would
    // otherwise reserve 4 GiB of labels.
    if (static_cast<std::int64_t>(meta.width) * meta.height > kMaxImagePixels)
        return "frame size " + std::to_string(meta.width) + "x" + std::to_string(meta.height) +
               " in the metadata is over the limit (" + std::to_string(kMaxImagePixels) + " pixels)";
    return {};
}
} // namespace

std::string decode_labels(const FrameMeta& meta, const Section& s, Plane<std::uint8_t>& out) {
    if (auto e = check_size(meta); !e.empty()) return "labels: " + e;
    const std::size_t n = static_cast<std::size_t>(meta.width) * meta.height;
    if (s.encoding == ENC_RAW) {
        if (s.data.size() != n) return "labels: " + std::to_string(s.data.size()) + " bytes, expected " + std::to_string(n);
        out.resize(meta.width, meta.height);
        std::memcpy(out.data(), s.data.data(), n);
        return {};
    }
    if (s.encoding == ENC_RLE) {
        std::vector<std::uint8_t> px;
        if (auto e = rle_decode(s.data, n, px); !e.empty()) return "labels: " + e;
        out.resize(meta.width, meta.height);
        std::memcpy(out.data(), px.data(), n);
        return {};
    }
    if (s.encoding == ENC_PNG) {
        Plane<std::uint8_t> p;
        if (auto e = png_decode_gray(s.data, p); !e.empty()) return "labels: " + e;
        if (p.width() != meta.width || p.height() != meta.height)
            return "labels: PNG is " + std::to_string(p.width()) + "x" + std::to_string(p.height()) + ", the metadata says " +
                   std::to_string(meta.width) + "x" + std::to_string(meta.height);
        out = std::move(p);
        return {};
    }
    return "labels: unknown encoding " + std::to_string(s.encoding);
}

std::string decode_m1(const FrameMeta& meta, const Section& s, ColorImage& out) {
    if (auto e = check_size(meta); !e.empty()) return "m1: " + e;
    ColorImage m;
    if (s.encoding == ENC_RAW) {
        const std::size_t n = static_cast<std::size_t>(meta.width) * meta.height * 3;
        if (s.data.size() != n) return "m1: " + std::to_string(s.data.size()) + " bytes, expected " + std::to_string(n);
        m = ColorImage(meta.width, meta.height);
        std::memcpy(m.pixels.data(), s.data.data(), n);
    } else if (s.encoding == ENC_PNG) {
        if (auto e = png_decode_rgb(s.data, m); !e.empty()) return "m1: " + e;
        if (m.width != meta.width || m.height != meta.height)
            return "m1: PNG is " + std::to_string(m.width) + "x" + std::to_string(m.height) + ", the metadata says " +
                   std::to_string(meta.width) + "x" + std::to_string(meta.height);
    } else {
        return "m1: unknown encoding " + std::to_string(s.encoding);
    }
    out = std::move(m);
    return {};
}

std::string decode_edge_frame(std::span<const std::uint8_t> payload, DecodedFrame& out) {
    DecodedFrame d;
    std::vector<Section> sections;
    if (auto e = parse_edge_frame(payload, d.meta, sections); !e.empty()) return e;
    if (auto e = check_size(d.meta); !e.empty()) return e;
    bool have_labels = false;
    for (const Section& s : sections) {
        if (s.kind == SEC_LABELS) {
            if (have_labels) return "labels: two label sections";
            if (auto e = decode_labels(d.meta, s, d.labels); !e.empty()) return e;
            have_labels = true;
        } else if (s.kind == SEC_M1) {
            if (auto e = decode_m1(d.meta, s, d.m1); !e.empty()) return e;
        }
    }
    if (!have_labels) return "the frame had no label section";
    out = std::move(d);
    return {};
}

void put_error(std::vector<std::uint8_t>& out, std::uint32_t request_id, std::uint16_t code, std::string_view message) {
    Header h;
    h.type = ERROR;
    h.request_id = request_id;
    h.payload_bytes = static_cast<std::uint32_t>(4 + message.size());
    put_header(out, h);
    put16(out, code);
    put16(out, 0);
    out.insert(out.end(), message.begin(), message.end());
}

std::string_view error_name(std::uint16_t code) {
    switch (code) {
    case E_BAD_MAGIC: return "bad_magic";
    case E_BAD_VERSION: return "bad_version";
    case E_TOO_LARGE: return "too_large";
    case E_UNKNOWN_TYPE: return "unknown_type";
    case E_BAD_PAYLOAD: return "bad_payload";
    case E_UNAUTHORIZED: return "unauthorized";
    case E_BUSY: return "busy";
    case E_NOT_READY: return "not_ready";
    case E_TIMEOUT: return "timeout";
    case E_DISABLED: return "disabled";
    default: return "unknown";
    }
}

} // namespace rfcam::proto
