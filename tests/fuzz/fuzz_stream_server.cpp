// SPDX-License-Identifier: MIT
// The stream server's request framing and handlers (RequestHandler), without a
// socket: the input is everything "the client" sends, cut into reads as the
// server reads them (never more than input_limit() held); between reads the
// fake clock moves, frames are published (encoded at once or later, as the
// encoder thread would), the client reads some, all or none of its replies,
// and the idle/send limits run. Properties: every reply is a well-formed
// message (known type, header + payload within limits, ERRORs with a known
// code, a reserved 0 and a one-line message, nothing after a fatal ERROR,
// EDGE_FRAMEs that decode to the published frame); the queued output never
// holds more than the reply budget plus one reply, nor more than one frame;
// the input held stays bounded; a token or the admin slot let through only
// what they should; the skipped fields never exceed clients.frames_skipped.
//
// Input: byte 0 flags (bit 0 token, bit 1 admin slot, bit 2 a frame from the
// start, bit 3 encodings made later, bits 4-5 read policy: none, all, part,
// every other step; bit 6 stale limits), byte 1 a seed for read and step
// sizes, then the client's bytes.
#include "fuzz_check.hpp"
#include "log.hpp"
#include "stream_server.hpp"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace rfcam;
using namespace rfcam::daemon;

constexpr std::uint64_t kMs = 1'000'000u;
constexpr int kW = 16, kH = 12;
const std::string kInfo = "{\"protocol\": 1, \"width\": 16}";
const std::string kStatus = "{\"healthy\": true, \"frames_published\": 1}";

/// Frame `id`'s pixels: labels a function of id % 3, M1 bytes (i + id) mod 256.
/// Built once and copied (a frame is published every fifth step: building
/// each pixel by pixel, instrumented, was a fifth of the target's time).
struct FramePixels {
    Plane<std::uint8_t> labels[3];
    Plane<float> confidence;
    std::vector<std::uint8_t> ramp; // M1 of frame id starts at ramp[id % 256]
    FramePixels() : ramp(kW * kH * 3 + 256) {
        for (int k = 0; k < 3; ++k) {
            labels[k].resize(kW, kH, 0);
            for (int i = 0; i < kW * kH; ++i) labels[k].data()[i] = static_cast<std::uint8_t>((i * 5 + k) % 3 == 0 ? i % 9 : 0);
        }
        confidence.resize(kW, kH, 0.25f);
        for (std::size_t i = 0; i < ramp.size(); ++i) ramp[i] = static_cast<std::uint8_t>(i);
    }
};

const FramePixels& pixels() {
    static const FramePixels px;
    return px;
}

std::shared_ptr<EdgeFrame> make_frame(std::uint64_t id, std::uint64_t now_ns) {
    const FramePixels& px = pixels();
    auto f = std::make_shared<EdgeFrame>();
    f->labels = px.labels[id % 3];
    f->confidence = px.confidence;
    f->m1 = ColorImage(kW, kH);
    std::memcpy(f->m1.pixels.data(), px.ramp.data() + id % 256, f->m1.pixels.size());
    f->meta.frame_id = id;
    f->meta.width = kW;
    f->meta.height = kH;
    f->meta.n_leds = 8;
    f->meta.published_ns = now_ns;
    f->interval_ns = 66 * kMs;
    return f;
}

/// The largest reply the handler may make: a frame with every section at its
/// largest encoding. RLE labels: 2 bytes a pixel when every run is 1 (value +
/// LEB128 run), twice the raw size. PNG: the raw bytes, a filter byte a row,
/// zlib's stored-block overhead and the PNG chunks (under 128 bytes at this size).
constexpr std::size_t kPngOverhead = kH + 128;
constexpr std::size_t kMaxFramePayload =
    4 + proto::kMetaBytes + 8 + std::max<std::size_t>(2 * kW * kH, kW * kH + kPngOverhead) + 8 + kW * kH * 4 + 8 +
    kW * kH * 3 + kPngOverhead;

bool fatal_code(std::uint16_t code) {
    return code == proto::E_BAD_MAGIC || code == proto::E_BAD_VERSION || code == proto::E_TOO_LARGE ||
           code == proto::E_UNAUTHORIZED || code == proto::E_BUSY || code == proto::E_TIMEOUT;
}

struct Checker {
    const ServerSettings& settings;
    bool token = false, admin = false;
    bool authed_seen = false; // a HELLO_REPLY came
    bool fatal_seen = false;  // a fatal ERROR came: nothing may follow it
    std::uint64_t skipped_sum = 0;
    std::size_t max_reply = 0;

    /// One whole reply, checked once.
    void check(const proto::Header& h, std::span<const std::uint8_t> p, std::uint64_t newest_id) {
        FUZZ_CHECK(h.magic == proto::kMagic);
        FUZZ_CHECK(h.version == proto::kVersion);
        FUZZ_CHECK(!fatal_seen);
        const std::size_t cap = std::max<std::size_t>({kMaxFramePayload, settings.max_request_bytes, 1024});
        FUZZ_CHECK(p.size() <= cap); // no reply over the cap
        max_reply = std::max(max_reply, p.size());
        if (token && !authed_seen) FUZZ_CHECK(h.type == proto::HELLO_REPLY || h.type == proto::ERROR);
        if (admin) FUZZ_CHECK(h.type != proto::EDGE_FRAME && h.type != proto::OK);
        switch (h.type) {
        case proto::HELLO_REPLY:
            authed_seen = true;
            FUZZ_CHECK(std::string(p.begin(), p.end()) == "{\"protocol\": 1, \"server\": \"rfcamd\"}");
            break;
        case proto::INFO: FUZZ_CHECK(std::string(p.begin(), p.end()) == kInfo); break;
        case proto::STATUS: FUZZ_CHECK(std::string(p.begin(), p.end()) == kStatus); break;
        case proto::OK: FUZZ_CHECK(p.empty()); break;
        case proto::PONG: FUZZ_CHECK(p.size() <= settings.max_request_bytes); break;
        case proto::ERROR: {
            FUZZ_CHECK(p.size() > 4);
            const auto code = static_cast<std::uint16_t>(p[0] | (p[1] << 8));
            FUZZ_CHECK(p[2] == 0 && p[3] == 0);
            FUZZ_CHECK(code >= proto::E_BAD_MAGIC && code <= proto::E_DISABLED); // disabled: GET_POSES (no picking here)
            FUZZ_CHECK(proto::error_name(code) != "unknown");
            for (std::size_t i = 4; i < p.size(); ++i) FUZZ_CHECK(p[i] != '\n' && p[i] != 0);
            if (fatal_code(code)) fatal_seen = true;
            break;
        }
        case proto::EDGE_FRAME: {
            proto::DecodedFrame d;
            FUZZ_CHECK(proto::decode_edge_frame(p, d).empty());
            FUZZ_CHECK(d.meta.width == kW && d.meta.height == kH);
            FUZZ_CHECK(d.meta.frame_id >= 1 && d.meta.frame_id <= newest_id);
            // Frames are a function of their id (FramePixels).
            FUZZ_CHECK(std::equal(d.labels.data(), d.labels.data() + kW * kH, pixels().labels[d.meta.frame_id % 3].data()));
            if (!d.m1.pixels.empty()) {
                FUZZ_CHECK(d.m1.width == kW && d.m1.height == kH);
                for (std::size_t i = 0; i < d.m1.pixels.size(); ++i)
                    FUZZ_CHECK(d.m1.pixels[i] == static_cast<std::uint8_t>(i + d.meta.frame_id));
            }
            skipped_sum += d.meta.skipped;
            break;
        }
        default: {
            const bool known_reply_type = false;
            FUZZ_CHECK(known_reply_type);
        }
        }
    }
};

/// Splits `bytes` into whole messages; returns the bytes they cover (all of
/// them when `whole`). Calls `on` for each.
template <class F>
std::size_t messages(std::span<const std::uint8_t> bytes, F&& on) {
    std::size_t off = 0;
    while (bytes.size() - off >= proto::kHeaderBytes) {
        const proto::Header h = proto::get_header(bytes.data() + off);
        if (bytes.size() - off - proto::kHeaderBytes < h.payload_bytes) break;
        on(h, bytes.subspan(off + proto::kHeaderBytes, h.payload_bytes));
        off += proto::kHeaderBytes + h.payload_bytes;
    }
    return off;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size < 2) return 0;
    static const bool quiet = (set_log_level(LogLevel::Off), true); // the server's log lines are not findings
    (void)quiet;
    const std::uint8_t flags = data[0], seed = data[1];
    const std::uint8_t* in = data + 2;
    const std::size_t n = size - 2;

    ServerSettings settings;
    settings.max_request_bytes = 1024;
    settings.idle_timeout_ms = 1000;
    settings.send_timeout_ms = 2000;
    settings.max_clients = 1;
    if (flags & 1) settings.token = "tok";
    Health health;
    std::shared_ptr<EdgeFrame> newest;
    std::uint64_t newest_id = 0, now = 1000 * kMs;
    const bool later = flags & 8;
    std::shared_ptr<EdgeFrame> enc_frame; // the "encoder thread"'s job
    std::shared_ptr<EdgeFrame> encoded;   // the newest frame it finished
    unsigned enc_bits = 0;
    RequestHandler::Hooks hooks;
    hooks.info = [] { return kInfo; };
    hooks.status = [] { return kStatus; };
    hooks.latest = [&] { return newest; };
    hooks.encode = [&](const std::shared_ptr<EdgeFrame>& f, unsigned bits) {
        if (!later) {
            encode(*f, bits);
        } else {
            if (enc_frame != f) enc_bits = 0;
            enc_frame = f;
            enc_bits |= bits;
        }
    };
    RequestHandler handler(settings, health, hooks);
    if (flags & 64) handler.set_stale_limit_ns(500 * kMs, 1500 * kMs);
    ClientState c;
    c.admin = flags & 2;
    c.authed = settings.token.empty();
    c.last_request_ns = c.last_progress_ns = now;
    if (flags & 4) newest = make_frame(newest_id = 1, now);

    Checker check{settings, !settings.token.empty(), c.admin};
    std::vector<std::uint8_t> reader; // what the client read, from the start of the message it is in
    const int policy = (flags >> 4) & 3;
    const std::size_t limit = handler.input_limit();
    std::size_t pos = 0;
    bool dropped = false;

    auto invariants = [&] {
        FUZZ_CHECK(c.in.size() <= limit);
        FUZZ_CHECK(c.out_off <= c.out.size());
        // The read part of the current message and what is queued make whole
        // messages. Walked header to header in place (a copy of up to a MiB
        // of queued replies four times a step was most of the target's time).
        const std::span<const std::uint8_t> queued(c.out.data() + c.out_off, c.pending());
        int frames = 0;
        std::size_t off = 0; // into `queued`, at a message boundary after the first
        if (!reader.empty()) {
            // The message the client is in the middle of: its header from both parts.
            std::uint8_t head[proto::kHeaderBytes];
            const std::size_t from_reader = std::min(reader.size(), proto::kHeaderBytes);
            FUZZ_CHECK(queued.size() >= proto::kHeaderBytes - from_reader);
            std::memcpy(head, reader.data(), from_reader);
            std::memcpy(head + from_reader, queued.data(), proto::kHeaderBytes - from_reader);
            const proto::Header h = proto::get_header(head);
            FUZZ_CHECK(h.magic == proto::kMagic);
            frames += h.type == proto::EDGE_FRAME ? 1 : 0;
            const std::size_t whole = proto::kHeaderBytes + h.payload_bytes;
            FUZZ_CHECK(whole > reader.size() && queued.size() >= whole - reader.size());
            off = whole - reader.size();
        }
        const std::size_t covered = off + messages(queued.subspan(off), [&](const proto::Header& h, std::span<const std::uint8_t> p) {
            FUZZ_CHECK(h.magic == proto::kMagic);
            frames += h.type == proto::EDGE_FRAME ? 1 : 0;
            (void)p;
        });
        FUZZ_CHECK(covered == queued.size());
        FUZZ_CHECK(frames <= 1); // at most one frame queued
        FUZZ_CHECK(frames == 0 || c.frame_queued());
        // The budget plus one reply (and the timeout ERROR a close may add).
        FUZZ_CHECK(c.pending() <= RequestHandler::kReplyBudget + proto::kHeaderBytes + kMaxFramePayload + 256);
    };
    auto client_reads = [&](std::size_t k) {
        k = std::min(k, c.pending());
        reader.insert(reader.end(), c.out.begin() + static_cast<std::ptrdiff_t>(c.out_off),
                      c.out.begin() + static_cast<std::ptrdiff_t>(c.out_off + k));
        c.sent(k);
        if (k) c.last_progress_ns = now;
        const std::size_t used = messages(reader, [&](const proto::Header& h, std::span<const std::uint8_t> p) {
            check.check(h, p, newest_id);
        });
        reader.erase(reader.begin(), reader.begin() + static_cast<std::ptrdiff_t>(used));
    };

    for (int step = 0; step < 4096 && !dropped; ++step) {
        const std::uint32_t r = static_cast<std::uint32_t>(seed) * 2654435761u + static_cast<std::uint32_t>(step) * 40503u;
        // The server reads what the socket has, up to its input limit.
        if (!c.closing && pos < n && c.in.size() < limit) {
            const std::size_t k = std::min({n - pos, limit - c.in.size(), std::size_t{1} + (r >> 7) % 3000});
            c.in.insert(c.in.end(), in + pos, in + pos + k);
            pos += k;
        }
        if (!c.closing && !c.in.empty()) handler.process(c, now);
        invariants();
        // Sometimes a new frame (sometimes two at once: the network thread saw only the second).
        if ((r >> 3) % 5 == 0) {
            newest_id += 1 + ((r >> 11) & 1);
            newest = make_frame(newest_id, now);
        }
        if (later && enc_frame && (r >> 13) % 3 == 0) {
            encode(*enc_frame, enc_bits);
            if (!encoded || encoded->meta.frame_id <= enc_frame->meta.frame_id) encoded = enc_frame;
            enc_frame.reset();
            enc_bits = 0;
        }
        handler.offer(c, newest, now, encoded);
        invariants();
        // The client reads none, all, part, or every other step.
        if (policy == 1 || (policy == 3 && step % 2 == 0)) client_reads(c.pending());
        else if (policy == 2) client_reads(1 + (r >> 5) % 5000);
        if (!c.closing && !c.in.empty() && !c.frame_queued()) handler.process(c, now);
        invariants();
        now += ((r >> 17) % 256) * kMs;
        if (handler.check_limits(c, now)) dropped = true;
        invariants();
        if (pos >= n && c.in.size() < proto::kHeaderBytes && (policy == 0 || c.pending() == 0) && step > 64) break;
    }
    // Whatever is still queued is checked too, and ends on a message boundary.
    client_reads(c.pending());
    FUZZ_CHECK(reader.empty());
    FUZZ_CHECK(check.skipped_sum <= health.frames_skipped_clients);
    FUZZ_CHECK(health.frames_skipped_clients <= newest_id);
    return 0;
}
