// SPDX-License-Identifier: MIT
// The rfcamd stream protocol (docs/protocol.md): message header, requests, edge-frame payloads, codecs.
//
// Shared by the server and the clients (rfcam get/stream/status). Every
// integer is little-endian. A message is a 16-byte header and a payload.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <cstdint>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::proto {

inline constexpr std::uint32_t kMagic = 0x31434652; // "RFC1" in memory order
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kHeaderBytes = 16;
inline constexpr std::uint16_t kDefaultPort = 7878;

enum Type : std::uint16_t {
    HELLO = 0x0001,        // u16 version, u16 token_len, token
    GET_INFO = 0x0002,     // empty
    GET_FRAME = 0x0003,    // FrameOptions (4 bytes) or empty
    SUBSCRIBE = 0x0004,    // FrameOptions (4 bytes) or empty
    UNSUBSCRIBE = 0x0005,  // empty
    GET_STATUS = 0x0006,   // empty
    PING = 0x0007,         // any payload, echoed
    GET_POSES = 0x0008,    // empty: the newest bin-picking result (docs/protocol.md, "POSES")
    HELLO_REPLY = 0x8001,  // JSON
    INFO = 0x8002,         // JSON
    EDGE_FRAME = 0x8003,   // EdgeFrame payload
    OK = 0x8005,           // empty
    STATUS = 0x8006,       // JSON
    PONG = 0x8007,         // the PING payload
    POSES = 0x8008,        // JSON: part poses of one edge frame (docs/picking.md)
    ERROR = 0x80FF,        // u16 code, u16 reserved, UTF-8 message
};

enum ErrorCode : std::uint16_t {
    E_BAD_MAGIC = 1,   // fatal: the connection closes
    E_BAD_VERSION = 2, // fatal
    E_TOO_LARGE = 3,   // fatal
    E_UNKNOWN_TYPE = 4,
    E_BAD_PAYLOAD = 5,
    E_UNAUTHORIZED = 6, // fatal
    E_BUSY = 7,         // fatal: too many clients
    E_NOT_READY = 8,    // GET_FRAME while capture is stalled, or no first frame in time (docs/protocol.md, "not_ready"); stays open
    E_TIMEOUT = 9,      // fatal: idle, or not reading (no send progress), the connection closes
    E_DISABLED = 10,    // the request's feature is off in the configuration (GET_POSES without [picking] enabled); stays open
};

enum Encoding : std::uint8_t { ENC_RAW = 0, ENC_RLE = 1, ENC_PNG = 2 };
enum SectionKind : std::uint8_t { SEC_LABELS = 1, SEC_CONFIDENCE = 2, SEC_M1 = 3 };
enum OptionFlags : std::uint8_t { OPT_CONFIDENCE = 0x01, OPT_M1 = 0x02 };

struct Header {
    std::uint32_t magic = kMagic;
    std::uint16_t version = kVersion;
    std::uint16_t type = 0;
    std::uint32_t request_id = 0;
    std::uint32_t payload_bytes = 0;
};

void put_header(std::vector<std::uint8_t>& out, const Header& h);
Header get_header(const std::uint8_t* p);

struct FrameOptions {
    std::uint8_t label_encoding = ENC_RAW;
    std::uint8_t flags = 0;
    std::uint8_t m1_encoding = ENC_RAW;
};
/// Parses a GET_FRAME/SUBSCRIBE payload: empty (defaults) or 4 bytes. Error text or empty.
std::string parse_frame_options(std::span<const std::uint8_t> payload, FrameOptions& out);
void put_frame_options(std::vector<std::uint8_t>& out, const FrameOptions& o);

/// Per-frame metadata (meta_bytes = 84 in version 1; readers skip what they do not know).
struct FrameMeta {
    std::uint64_t frame_id = 0;
    std::uint64_t m1_sequence = 0, m2_sequence = 0;
    std::uint32_t m1_mcu_counter = 0, m2_mcu_counter = 0;
    std::uint64_t m1_timestamp_ns = 0, m2_timestamp_ns = 0;
    std::uint8_t newest = 0; // 0: the M1 frame completed the pair, 1: the M2 frame
    std::uint8_t n_leds = 0;
    std::uint16_t width = 0, height = 0;
    std::uint32_t extraction_us = 0;
    std::uint64_t published_ns = 0;
    std::uint64_t dropped_frames = 0; // frames the daemon dropped since start, every reason
    std::uint32_t skipped = 0;        // subscription frames it will never get since its previous one (GET_FRAME: 0)
};
inline constexpr std::uint32_t kMetaBytes = 84;

struct Section {
    std::uint8_t kind = 0, encoding = 0;
    std::span<const std::uint8_t> data;
};

/// Writes the payload of an EDGE_FRAME (after the header).
void put_frame_meta(std::vector<std::uint8_t>& out, const FrameMeta& m, std::uint32_t sections);
void put_section(std::vector<std::uint8_t>& out, std::uint8_t kind, std::uint8_t encoding,
                 std::span<const std::uint8_t> data);

/// Parses an EDGE_FRAME payload (sections point into `payload`). Error text or empty.
std::string parse_edge_frame(std::span<const std::uint8_t> payload, FrameMeta& meta, std::vector<Section>& sections);

/// Run-length code for label maps: repeated (u8 value, LEB128 run >= 1).
void rle_encode(std::span<const std::uint8_t> in, std::vector<std::uint8_t>& out);
std::string rle_decode(std::span<const std::uint8_t> in, std::size_t expected, std::vector<std::uint8_t>& out);

/// PNG in memory (8-bit gray or RGB). Error text or empty.
std::string png_encode_gray(ConstByteView plane, std::vector<std::uint8_t>& out);
std::string png_encode_rgb(const ColorImage& image, std::vector<std::uint8_t>& out);
std::string png_decode_gray(std::span<const std::uint8_t> in, Plane<std::uint8_t>& out);
std::string png_decode_rgb(std::span<const std::uint8_t> in, ColorImage& out);

/// Decodes the label section into a plane of meta.width x meta.height (both
/// at least 1; a PNG of another size is an error). Error text or empty.
std::string decode_labels(const FrameMeta& meta, const Section& s, Plane<std::uint8_t>& out);
/// Decodes an M1 section (raw RGB or PNG) of meta.width x meta.height. Error text or empty.
std::string decode_m1(const FrameMeta& meta, const Section& s, ColorImage& out);

/// An EDGE_FRAME as a client uses it.
struct DecodedFrame {
    FrameMeta meta;
    Plane<std::uint8_t> labels; // always present after a successful decode
    ColorImage m1;              // empty unless the frame had an M1 section
};
/// Parses an EDGE_FRAME payload and decodes its label map and M1 image,
/// checking every size (what `rfcam get` does with a frame). Whatever the
/// bytes, it returns one line of error text (empty on success) and never
/// throws or prints.
std::string decode_edge_frame(std::span<const std::uint8_t> payload, DecodedFrame& out);

/// The ERROR payload.
void put_error(std::vector<std::uint8_t>& out, std::uint32_t request_id, std::uint16_t code, std::string_view message);
std::string_view error_name(std::uint16_t code);

} // namespace rfcam::proto
