// SPDX-License-Identifier: MIT
// The TCP stream server: many clients on one poll() thread, newest frame only, slow clients skip.
#include "stream_server.hpp"

#include <pthread.h>
#include <algorithm>

#include "json_text.hpp"
#include "listen_socket.hpp"
#include "log.hpp"
#include "rfcam/camera/clock.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <exception>
#include <fcntl.h>
#include <list>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <unistd.h>

namespace rfcam::daemon {

// ---------------------------------------------------------------- encodings

unsigned encodings_needed(const proto::FrameOptions& o) {
    unsigned b = 0;
    if (o.label_encoding == proto::ENC_RLE) b |= NEED_RLE;
    else if (o.label_encoding == proto::ENC_PNG) b |= NEED_PNG;
    if ((o.flags & proto::OPT_M1) && o.m1_encoding == proto::ENC_PNG) b |= NEED_M1_PNG;
    return b;
}

unsigned encode(EdgeFrame& f, unsigned bits) {
    unsigned made = 0;
    for (const unsigned b : {NEED_RLE, NEED_PNG, NEED_M1_PNG}) { // cheapest first
        if (!(bits & b)) continue;
        if (f.claimed.fetch_or(b, std::memory_order_acq_rel) & b) continue; // made, or being made
        bool ok = false;
        try {
            if (b == NEED_RLE) {
                proto::rle_encode({f.labels.data(), static_cast<std::size_t>(f.labels.width()) * f.labels.height()}, f.rle);
                ok = true;
            } else if (b == NEED_PNG) {
                ok = f.labels.width() > 0 && f.labels.height() > 0 && proto::png_encode_gray(f.labels.view(), f.png).empty();
            } else {
                ok = f.m1.width > 0 && f.m1.height > 0 && proto::png_encode_rgb(f.m1, f.m1_png).empty();
            }
        } catch (const std::exception&) {
            ok = false;
        }
        if (!ok) f.failed.fetch_or(b, std::memory_order_relaxed);
        f.ready.fetch_or(b, std::memory_order_release);
        made |= b;
    }
    return made;
}

// ---------------------------------------------------------------- client state

void ClientState::sent(std::size_t n) {
    out_off += n;
    if (out_off >= out.size()) {
        out.clear(); // keeps the capacity: the buffer is reused
        out_off = frame_end = 0;
        if (out.capacity() > (16u << 20)) out.shrink_to_fit(); // after a huge reply, not kept forever
    }
}

void ClientState::discard_output() {
    out.clear();
    out_off = frame_end = 0;
}

namespace {
constexpr int kEncoderNice = 10; // the PNG encoder thread's nice value (the HTTP threads' too)

/// Before appending `extra` bytes: drops what was sent (when it is most of the
/// buffer) and grows the buffer geometrically (never exactly).
void make_room(ClientState& c, std::size_t extra) {
    if (c.out_off > 0 && (c.out_off == c.out.size() || c.out_off >= c.out.size() / 2)) {
        c.out.erase(c.out.begin(), c.out.begin() + static_cast<std::ptrdiff_t>(c.out_off));
        c.frame_end = c.frame_end > c.out_off ? c.frame_end - c.out_off : 0;
        c.out_off = 0;
    }
    const std::size_t need = c.out.size() + extra;
    if (need > c.out.capacity()) c.out.reserve(std::max(need, c.out.capacity() * 2));
}

std::uint64_t ms_of(std::uint64_t ns) { return ns / 1'000'000u; }
} // namespace

// ---------------------------------------------------------------- request handler

RequestHandler::RequestHandler(const ServerSettings& settings, Health& health, Hooks hooks)
    : settings_(settings), health_(health), hooks_(std::move(hooks)) {}

std::size_t RequestHandler::input_limit() const {
    return std::max<std::size_t>(64 * 1024, proto::kHeaderBytes + settings_.max_request_bytes);
}

unsigned RequestHandler::needs(const ClientState& c) {
    unsigned b = 0;
    if (c.subscribed) b |= encodings_needed(c.sub_options);
    if (c.pending_get) b |= encodings_needed(c.get_options);
    return b;
}

void RequestHandler::reply_json(ClientState& c, std::uint16_t type, std::uint32_t id, const std::string& json) {
    make_room(c, proto::kHeaderBytes + json.size());
    proto::Header h;
    h.type = type;
    h.request_id = id;
    h.payload_bytes = static_cast<std::uint32_t>(json.size());
    proto::put_header(c.out, h);
    c.out.insert(c.out.end(), json.begin(), json.end());
}

void RequestHandler::error(ClientState& c, std::uint32_t id, std::uint16_t code, const std::string& msg, bool fatal) {
    ++health_.request_errors;
    make_room(c, proto::kHeaderBytes + 4 + msg.size());
    proto::put_error(c.out, id, code, msg);
    if (fatal) c.closing = true;
    RFCAM_LOG(Server, Debug) << c.peer << ": " << proto::error_name(code) << ": " << msg;
}

namespace {
unsigned bits_for(const EdgeFrame& f, const proto::FrameOptions& o) {
    unsigned bits = encodings_needed(o);
    if (f.m1.width == 0) bits &= ~NEED_M1_PNG; // no M1 section at all
    return bits;
}
} // namespace

std::shared_ptr<EdgeFrame> RequestHandler::pick(const std::shared_ptr<EdgeFrame>& latest,
                                                const std::shared_ptr<EdgeFrame>& encoded, const proto::FrameOptions& o) {
    if (ready_for(latest, o)) return latest;
    if (encoded && encoded != latest && encoded->meta.frame_id < latest->meta.frame_id && encoded->has(bits_for(*encoded, o)))
        return encoded;
    return nullptr;
}

bool RequestHandler::ready_for(const std::shared_ptr<EdgeFrame>& f, const proto::FrameOptions& o) {
    const unsigned bits = bits_for(*f, o);
    if (f->has(bits)) return true;
    const unsigned missing = bits & ~f->claimed.load(std::memory_order_acquire);
    if (missing && hooks_.encode) hooks_.encode(f, missing);
    return f->has(bits); // an encoder that ran at once (tests, the fuzz target)
}

void RequestHandler::queue_frame(ClientState& c, const EdgeFrame& e, const proto::FrameOptions& o,
                                 std::uint32_t request_id, std::uint32_t skipped) {
    const unsigned ready = e.ready.load(std::memory_order_acquire);
    const unsigned good = ready & ~e.failed.load(std::memory_order_relaxed);
    std::span<const std::uint8_t> labels(e.labels.data(), static_cast<std::size_t>(e.labels.width()) * e.labels.height());
    std::uint8_t label_enc = proto::ENC_RAW; // an encoding that failed goes out raw
    if (o.label_encoding == proto::ENC_RLE && (good & NEED_RLE)) labels = e.rle, label_enc = proto::ENC_RLE;
    else if (o.label_encoding == proto::ENC_PNG && (good & NEED_PNG)) labels = e.png, label_enc = proto::ENC_PNG;
    std::span<const std::uint8_t> conf;
    if ((o.flags & proto::OPT_CONFIDENCE) && e.confidence.width() > 0)
        conf = {reinterpret_cast<const std::uint8_t*>(e.confidence.data()),
                static_cast<std::size_t>(e.confidence.width()) * e.confidence.height() * sizeof(float)};
    std::span<const std::uint8_t> m1;
    std::uint8_t m1_enc = proto::ENC_RAW;
    if ((o.flags & proto::OPT_M1) && e.m1.width > 0) {
        if (o.m1_encoding == proto::ENC_PNG && (good & NEED_M1_PNG)) {
            m1 = e.m1_png;
            m1_enc = proto::ENC_PNG;
        } else {
            m1 = e.m1.pixels;
        }
    }
    const std::uint32_t sections = 1 + (conf.empty() ? 0 : 1) + (m1.empty() ? 0 : 1);
    std::size_t payload = 4 + proto::kMetaBytes + 8 + labels.size();
    if (!conf.empty()) payload += 8 + conf.size();
    if (!m1.empty()) payload += 8 + m1.size();
    proto::FrameMeta meta = e.meta;
    meta.skipped = skipped;
    proto::Header h;
    h.type = proto::EDGE_FRAME;
    h.request_id = request_id;
    h.payload_bytes = static_cast<std::uint32_t>(payload);
    make_room(c, proto::kHeaderBytes + payload);
    proto::put_header(c.out, h);
    proto::put_frame_meta(c.out, meta, sections);
    proto::put_section(c.out, proto::SEC_LABELS, label_enc, labels);
    if (!conf.empty()) proto::put_section(c.out, proto::SEC_CONFIDENCE, proto::ENC_RAW, conf);
    if (!m1.empty()) proto::put_section(c.out, proto::SEC_M1, m1_enc, m1);
    c.frame_end = c.out.size();
    ++health_.frames_sent;
}

void RequestHandler::serve_get(ClientState& c, const std::shared_ptr<EdgeFrame>& latest, std::uint64_t now_ns,
                               const std::shared_ptr<EdgeFrame>& encoded) {
    // One frame at a time, and within the reply budget (the GET_FRAME waits until the client reads).
    if (!c.pending_get || c.closing || c.frame_queued() || c.pending() >= kReplyBudget) return;
    if (!latest) {
        if (first_ns_ && now_ns > c.pending_get_ns && now_ns - c.pending_get_ns > first_ns_) {
            c.pending_get = false;
            error(c, c.pending_get_id, proto::E_NOT_READY,
                  "no frame yet: nothing published in the " + std::to_string(ms_of(first_ns_)) +
                      " ms since the request (capture not running; see STATUS healthy, last_frame_age_ms)",
                  false);
        }
        return;
    }
    const std::uint64_t published = latest->meta.published_ns;
    const std::uint64_t age = now_ns > published ? now_ns - published : 0;
    // Stale: older than the limit and than 4 of the intervals before it (a slow machine is not a stall).
    if (stale_ns_ && age > stale_ns_ && age / 4 > latest->interval_ns) {
        c.pending_get = false;
        error(c, c.pending_get_id, proto::E_NOT_READY,
              "capture stalled: the newest frame (" + std::to_string(latest->meta.frame_id) + ") is " +
                  std::to_string(ms_of(age)) + " ms old, the limit is " + std::to_string(ms_of(stale_ns_)) +
                  " ms (see STATUS healthy, last_frame_age_ms)",
              false);
        return;
    }
    const std::shared_ptr<EdgeFrame> f = pick(latest, encoded, c.get_options);
    if (!f) return; // its encoding is being made: answered when ready
    c.pending_get = false;
    queue_frame(c, *f, c.get_options, c.pending_get_id, 0);
}

void RequestHandler::offer(ClientState& c, const std::shared_ptr<EdgeFrame>& latest, std::uint64_t now_ns,
                           const std::shared_ptr<EdgeFrame>& encoded) {
    if (c.closing) return;
    serve_get(c, latest, now_ns, encoded);
    if (!c.subscribed || !latest || latest->meta.frame_id <= c.counted_upto) return; // nothing new for it
    // The newest frame it can be sent: the latest, or while the latest's
    // encoding is being made the newest the encoder finished.
    const std::shared_ptr<EdgeFrame> f = pick(latest, encoded, c.sub_options);
    if (!f) return;
    const std::uint64_t id = f->meta.frame_id;
    if (id <= c.counted_upto) return;
    // Frames older than the newest can never reach it (newest wins): skipped, counted once.
    if (id - 1 > c.counted_upto) {
        const std::uint64_t n = id - 1 - c.counted_upto;
        health_.frames_skipped_clients += n;
        c.skipped_since = static_cast<std::uint32_t>(std::min<std::uint64_t>(UINT32_MAX, c.skipped_since + n));
        c.counted_upto = id - 1;
    }
    // At most one frame queued: the newest waits for the previous one to leave.
    if (c.frame_queued() || c.pending() >= kReplyBudget) return;
    queue_frame(c, *f, c.sub_options, c.subscribe_id, c.skipped_since);
    c.skipped_since = 0;
    c.counted_upto = id;
}

bool RequestHandler::handle(ClientState& c, const proto::Header& h, std::span<const std::uint8_t> payload,
                            std::uint64_t now_ns) {
    if (!settings_.token.empty() && !c.authed && h.type != proto::HELLO) {
        error(c, h.request_id, proto::E_UNAUTHORIZED, "send HELLO with the token first", true);
        return false;
    }
    if (c.admin && h.type != proto::HELLO && h.type != proto::GET_INFO && h.type != proto::GET_STATUS &&
        h.type != proto::PING) {
        error(c, h.request_id, proto::E_BUSY,
              "too many clients (limit " + std::to_string(settings_.max_clients) +
                  "): this connection may ask for INFO, STATUS and PING only",
              true);
        return false;
    }
    switch (h.type) {
    case proto::HELLO: {
        if (payload.size() < 4) {
            error(c, h.request_id, proto::E_BAD_PAYLOAD, "HELLO needs u16 version, u16 token_len", false);
            return true;
        }
        const std::size_t tl = payload[2] | (payload[3] << 8);
        if (payload.size() != 4 + tl) {
            error(c, h.request_id, proto::E_BAD_PAYLOAD, "HELLO token length disagrees with the payload", false);
            return true;
        }
        const std::string token(payload.begin() + 4, payload.end());
        if (!settings_.token.empty() && token != settings_.token) {
            error(c, h.request_id, proto::E_UNAUTHORIZED, "wrong token", true);
            return false;
        }
        c.authed = true;
        reply_json(c, proto::HELLO_REPLY, h.request_id,
                   json_text(nlohmann::ordered_json{{"protocol", 1}, {"server", "rfcamd"}}));
        return true;
    }
    case proto::GET_INFO:
        reply_json(c, proto::INFO, h.request_id, hooks_.info ? hooks_.info() : "{}");
        return true;
    case proto::GET_STATUS:
        reply_json(c, proto::STATUS, h.request_id, hooks_.status ? hooks_.status() : "{}");
        return true;
    case proto::PING: {
        make_room(c, proto::kHeaderBytes + payload.size());
        proto::Header r;
        r.type = proto::PONG;
        r.request_id = h.request_id;
        r.payload_bytes = static_cast<std::uint32_t>(payload.size());
        proto::put_header(c.out, r);
        c.out.insert(c.out.end(), payload.begin(), payload.end());
        return true;
    }
    case proto::GET_FRAME:
    case proto::SUBSCRIBE: {
        proto::FrameOptions o;
        if (auto e = proto::parse_frame_options(payload, o); !e.empty()) {
            error(c, h.request_id, proto::E_BAD_PAYLOAD, e, false);
            return true;
        }
        const std::shared_ptr<EdgeFrame> latest = hooks_.latest ? hooks_.latest() : nullptr;
        if (h.type == proto::SUBSCRIBE) {
            c.subscribed = true;
            c.subscribe_id = h.request_id;
            c.sub_options = o;
            c.counted_upto = latest ? latest->meta.frame_id : 0; // from the next new frame on
            c.skipped_since = 0;
            reply_json(c, proto::OK, h.request_id, "");
            return true;
        }
        c.get_options = o;
        c.pending_get = true;
        c.pending_get_id = h.request_id;
        c.pending_get_ns = now_ns;
        serve_get(c, latest, now_ns, nullptr);
        return true;
    }
    case proto::GET_POSES: {
        if (!payload.empty()) {
            error(c, h.request_id, proto::E_BAD_PAYLOAD, "GET_POSES takes no payload", false);
            return true;
        }
        const PosesReply r = poses_ ? poses_()
                                    : PosesReply{proto::E_DISABLED, "picking is not available in this server"};
        if (r.error) error(c, h.request_id, r.error, r.text, false);
        else reply_json(c, proto::POSES, h.request_id, r.text);
        return true;
    }
    case proto::UNSUBSCRIBE:
        c.subscribed = false;
        c.skipped_since = 0;
        reply_json(c, proto::OK, h.request_id, "");
        return true;
    default:
        error(c, h.request_id, proto::E_UNKNOWN_TYPE, "unknown message type " + std::to_string(h.type), false);
        return true;
    }
}

RequestHandler::Stop RequestHandler::process(ClientState& c, std::uint64_t now_ns) {
    std::size_t off = 0;
    int handled = 0;
    Stop why = Stop::NeedInput;
    for (;;) {
        if (c.closing) {
            why = Stop::Closing;
            break;
        }
        if (hooks_.stop && hooks_.stop()) {
            why = Stop::Stopped;
            break;
        }
        if (c.in.size() - off < proto::kHeaderBytes) break;
        const proto::Header h = proto::get_header(c.in.data() + off);
        if (h.magic != proto::kMagic) {
            error(c, h.request_id, proto::E_BAD_MAGIC, "not an rfcam message (bad magic)", true);
            continue;
        }
        if (h.version != proto::kVersion) {
            error(c, h.request_id, proto::E_BAD_VERSION,
                  "protocol version " + std::to_string(h.version) + " unsupported (server speaks 1)", true);
            continue;
        }
        if (h.payload_bytes > settings_.max_request_bytes) {
            error(c, h.request_id, proto::E_TOO_LARGE,
                  "request payload " + std::to_string(h.payload_bytes) + " bytes exceeds the limit of " +
                      std::to_string(settings_.max_request_bytes),
                  true);
            continue;
        }
        if (c.in.size() - off < proto::kHeaderBytes + h.payload_bytes) break; // wait for the rest
        // The budget, per message: a client that does not read its replies
        // gets no more handled until it does; one frame at a time.
        if (c.pending() >= kReplyBudget) {
            why = Stop::Budget;
            break;
        }
        if (h.type == proto::GET_FRAME && (c.pending_get || c.frame_queued())) {
            why = Stop::FrameBusy;
            break;
        }
        if (handled >= kMessagesPerTurn) {
            why = Stop::Turn;
            break;
        }
        c.last_request_ns = now_ns;
        handle(c, h, {c.in.data() + off + proto::kHeaderBytes, h.payload_bytes}, now_ns);
        off += proto::kHeaderBytes + h.payload_bytes;
        ++handled;
    }
    if (c.closing) c.in.clear(); // nothing more is read or handled
    else c.in.erase(c.in.begin(), c.in.begin() + static_cast<std::ptrdiff_t>(std::min(off, c.in.size())));
    return why;
}

bool RequestHandler::check_limits(ClientState& c, std::uint64_t now_ns) {
    auto older_than = [now_ns](std::uint64_t t, int ms) {
        return now_ns > t && now_ns - t > static_cast<std::uint64_t>(ms) * 1'000'000u;
    };
    // Closing for a timeout: an ERROR after what is queued (whole messages),
    // nothing more, then the connection closes once that is flushed or after
    // 1 s more without progress.
    auto close_with = [&](const std::string& why) {
        make_room(c, proto::kHeaderBytes + 4 + why.size());
        proto::put_error(c.out, 0, proto::E_TIMEOUT, why);
        c.closing = true;
        c.subscribed = c.pending_get = false;
        c.in.clear();
        c.last_progress_ns = now_ns;
    };
    if (c.closing && c.pending() == 0) return true;
    if (!c.closing && c.pending() > 0 && older_than(c.last_progress_ns, settings_.send_timeout_ms)) {
        ++health_.clients_closed_slow;
        RFCAM_LOG(Server, Info) << c.peer << ": closed, no send progress for " << settings_.send_timeout_ms << " ms";
        close_with("closed: no send progress for " + std::to_string(settings_.send_timeout_ms) +
                   " ms (the client does not read)");
    } else if (!c.closing && !c.subscribed && !c.pending_get && c.pending() == 0 &&
               older_than(c.last_request_ns, settings_.idle_timeout_ms)) {
        ++health_.clients_closed_idle;
        RFCAM_LOG(Server, Debug) << c.peer << ": closed, idle";
        close_with("closed: no request for " + std::to_string(settings_.idle_timeout_ms) + " ms");
    } else if (c.closing && older_than(c.last_progress_ns, 1000)) {
        return true; // a fatal error reply the peer does not read
    }
    return false;
}

// ---------------------------------------------------------------- server

struct StreamServer::Client : ClientState {
    int fd = -1;
};

StreamServer::StreamServer(const ServerSettings& settings, Health& health, JsonFn info, JsonFn status)
    : settings_(settings), health_(health),
      handler_(settings_, health,
               RequestHandler::Hooks{std::move(info), std::move(status), [this] { return latest(); },
                                     [this](const std::shared_ptr<EdgeFrame>& f, unsigned bits) { request_encoding(f, bits); },
                                     [this] { return stop_.load(std::memory_order_relaxed); }}) {}

StreamServer::~StreamServer() { stop(); }

int StreamServer::start() {
    int bound = 0;
    const int fd = listen_tcp(settings_.bind, settings_.port, 128, "server", error_, bound);
    if (fd < 0) return fd;
    listen_fd_ = fd;
    port_ = bound;
    wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    stop_ = false;
    thread_ = std::thread([this] { loop(); });
    encoder_ = std::thread([this] { encoder_loop(); });
    RFCAM_LOG(Server, Info) << "listening on " << settings_.bind << ":" << port_;
    return 0;
}

void StreamServer::stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    wake();
    thread_.join();
    {
        std::lock_guard lock(enc_mutex_);
        enc_frame_.reset();
        enc_bits_ = 0;
    }
    enc_cv_.notify_all();
    if (encoder_.joinable()) encoder_.join();
    ::close(listen_fd_);
    ::close(wake_fd_);
    listen_fd_ = wake_fd_ = -1;
}

void StreamServer::wake() {
    std::uint64_t one = 1;
    [[maybe_unused]] auto n = ::write(wake_fd_, &one, sizeof one);
}

std::shared_ptr<EdgeFrame> StreamServer::latest() {
    std::lock_guard lock(latest_mutex_);
    return latest_;
}

void StreamServer::publish(std::shared_ptr<EdgeFrame> frame) {
    const unsigned want = demand_.load(std::memory_order_relaxed);
    // RLE is cheap (well under a millisecond at 640x480): made here, before
    // any client sees the frame, so RLE subscribers never wait for PNG work.
    if (want & NEED_RLE) encode(*frame, NEED_RLE);
    const std::shared_ptr<EdgeFrame> f = frame;
    {
        std::lock_guard lock(latest_mutex_);
        frame->interval_ns = latest_ && frame->meta.published_ns > latest_->meta.published_ns
                                 ? frame->meta.published_ns - latest_->meta.published_ns
                                 : 0;
        latest_ = std::move(frame);
        handoff_ = f;
    }
    wake();
}

void StreamServer::request_encoding(const std::shared_ptr<EdgeFrame>& f, unsigned bits) {
    {
        std::lock_guard lock(enc_mutex_);
        if (stop_) return;
        if (enc_frame_ == f) {
            enc_bits_ |= bits;
        } else if (!enc_frame_ || enc_frame_->meta.frame_id <= f->meta.frame_id) { // newest wins
            enc_frame_ = f;
            enc_bits_ = bits;
        } else {
            return;
        }
    }
    enc_cv_.notify_one();
}

void StreamServer::encoder_loop() {
    // PNG encodings of M1 take 20-30 ms a frame at 640x480: at a lower
    // priority than the network thread, they never hold up its sends to the
    // other subscribers (Linux: a thread's nice value is its own).
    pthread_setname_np(pthread_self(), "rfcamd-png");
    [[maybe_unused]] const int r = ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kEncoderNice);
    for (;;) {
        std::shared_ptr<EdgeFrame> f;
        unsigned bits = 0;
        {
            std::unique_lock lock(enc_mutex_);
            enc_cv_.wait(lock, [&] { return stop_ || (enc_frame_ && enc_bits_); });
            if (stop_) return;
            f = std::move(enc_frame_);
            bits = enc_bits_;
            enc_bits_ = 0;
        }
        // A frame's whole job (cheapest first), then the newest frame asked
        // for: a client waiting for several encodings of one frame gets them
        // all, even when encoding takes longer than a frame period.
        bool made = false;
        for (const unsigned b : {NEED_RLE, NEED_PNG, NEED_M1_PNG}) {
            if (stop_) return;
            if (bits & b) made = encode(*f, b) != 0 || made;
        }
        {
            std::lock_guard lock(latest_mutex_);
            if (!encoded_ || encoded_->meta.frame_id <= f->meta.frame_id) encoded_ = f;
        }
        if (made) wake();
    }
}

bool StreamServer::read_client(Client& c) {
    const std::size_t limit = handler_.input_limit();
    for (int rounds = 0; rounds < 4 && c.in.size() < limit; ++rounds) {
        const std::size_t old = c.in.size();
        const std::size_t chunk = std::min<std::size_t>(limit - old, 16384);
        c.in.resize(old + chunk);
        const ssize_t n = ::recv(c.fd, c.in.data() + old, chunk, 0);
        if (n <= 0) {
            c.in.resize(old);
            if (n == 0) return false;
            return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
        }
        c.in.resize(old + static_cast<std::size_t>(n));
        if (static_cast<std::size_t>(n) < chunk) break;
    }
    return true;
}

bool StreamServer::flush(Client& c) {
    while (c.pending() > 0) {
        const ssize_t n = ::send(c.fd, c.out.data() + c.out_off, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
        c.sent(static_cast<std::size_t>(n));
        c.last_progress_ns = camera::boottime_ns();
    }
    return true;
}

void StreamServer::loop() {
    pthread_setname_np(pthread_self(), "rfcamd-net"); // for top -H, perf and gdb
    std::list<Client> clients;
    std::vector<pollfd> fds;
    std::vector<Client*> polled;
    const std::size_t input_limit = handler_.input_limit();
    bool again = false; // a client still has whole requests after its turn: poll without waiting
    auto gone = [](Client& c) {
        c.closing = true;
        c.discard_output();
        c.in.clear();
    };
    while (!stop_) {
        fds.clear();
        polled.clear();
        fds.push_back({listen_fd_, POLLIN, 0});
        fds.push_back({wake_fd_, POLLIN, 0});
        for (Client& c : clients) {
            short ev = 0;
            if (!c.closing && c.in.size() < input_limit) ev |= POLLIN; // bounded input: the kernel holds the rest
            if (c.pending() > 0) ev |= POLLOUT;
            fds.push_back({c.fd, ev, 0});
            polled.push_back(&c);
        }
        const int r = ::poll(fds.data(), fds.size(), again ? 0 : 100);
        again = false;
        if (r < 0 && errno != EINTR) {
            RFCAM_LOG(Server, Error) << "poll: " << std::strerror(errno);
            break;
        }
        if (stop_) break;
        const std::uint64_t now = camera::boottime_ns();
        if (fds[1].revents & POLLIN) {
            std::uint64_t v;
            [[maybe_unused]] auto n = ::read(wake_fd_, &v, sizeof v);
        }
        if (fds[0].revents & POLLIN) {
            for (int i = 0; i < 64; ++i) {
                sockaddr_in a{};
                socklen_t len = sizeof a;
                const int fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
                if (fd < 0) break;
                char ip[INET_ADDRSTRLEN] = "?";
                inet_ntop(AF_INET, &a.sin_addr, ip, sizeof ip);
                const std::string peer = std::string(ip) + ":" + std::to_string(ntohs(a.sin_port));
                // One slot above the limit, for seeing why the sensor is full:
                // HELLO, GET_INFO, GET_STATUS and PING only.
                const bool admin_free =
                    std::none_of(clients.begin(), clients.end(), [](const Client& k) { return k.admin; });
                const auto regular = std::count_if(clients.begin(), clients.end(), [](const Client& k) { return !k.admin; });
                const bool full = regular >= settings_.max_clients;
                if (full && !admin_free) {
                    std::vector<std::uint8_t> msg;
                    proto::put_error(msg, 0, proto::E_BUSY,
                                     "too many clients (limit " + std::to_string(settings_.max_clients) + ")");
                    [[maybe_unused]] auto n = ::send(fd, msg.data(), msg.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
                    ::close(fd);
                    ++health_.clients_rejected;
                    RFCAM_LOG(Server, Warn) << peer << ": rejected, " << clients.size() << " clients connected";
                    continue;
                }
                int one = 1;
                setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
                Client& c = clients.emplace_back();
                c.admin = full;
                c.fd = fd;
                c.peer = peer;
                c.authed = settings_.token.empty();
                c.last_request_ns = c.last_progress_ns = now;
                ++health_.clients_total;
                RFCAM_LOG(Server, Debug) << peer << ": connected";
            }
        }
        // Bytes in and out, then each client's turn at its requests (bounded).
        for (std::size_t i = 0; i < polled.size() && !stop_; ++i) {
            Client& c = *polled[i];
            const short re = fds[i + 2].revents;
            bool alive = !(re & (POLLERR | POLLNVAL));
            if (alive && (re & (POLLIN | POLLHUP)) && !c.closing) alive = read_client(c);
            if (alive && (re & POLLHUP) && c.in.size() >= input_limit) alive = false; // hung up, nothing more to read
            if (alive && (re & POLLOUT)) alive = flush(c);
            if (!alive) gone(c);
        }
        for (Client& c : clients) {
            if (stop_) break;
            if (!c.closing && !c.in.empty() && handler_.process(c, now) == RequestHandler::Stop::Turn) again = true;
        }
        if (stop_) break;
        // The newest frame: to every subscriber with no frame queued (the others skip it), and to waiting GET_FRAMEs.
        const std::shared_ptr<EdgeFrame> newest = latest();
        std::shared_ptr<EdgeFrame> encoded;
        {
            std::lock_guard lock(latest_mutex_);
            encoded = encoded_;
        }
        unsigned want = 0;
        for (Client& c : clients) want |= RequestHandler::needs(c);
        demand_.store(want, std::memory_order_relaxed);
        for (Client& c : clients) {
            if (stop_) break;
            if (c.closing && c.pending() == 0) continue;
            handler_.offer(c, newest, now, encoded);
            if (c.pending() > 0 && !flush(c)) gone(c);
            // Output drained: requests held back by the budget can go on (next turn).
            if (!c.closing && !c.in.empty() && !c.frame_queued() && c.pending() < RequestHandler::kReplyBudget &&
                c.in.size() >= proto::kHeaderBytes && handler_.process(c, now) == RequestHandler::Stop::Turn)
                again = true;
        }
        // The frame has gone to every client: now the PNG work they want and the other consumers.
        std::shared_ptr<EdgeFrame> handoff;
        {
            std::lock_guard lock(latest_mutex_);
            if (handoff_ == newest) handoff = std::move(handoff_); // one published during the fan-out waits for its own
        }
        if (handoff) {
            if (const unsigned png = want & (NEED_PNG | NEED_M1_PNG)) request_encoding(handoff, png);
            if (after_fanout_) after_fanout_(handoff);
        }
        // Limits and closing (the clock again: the timestamps above may be newer than `now`).
        const std::uint64_t later = camera::boottime_ns();
        for (auto it = clients.begin(); it != clients.end();) {
            if (handler_.check_limits(*it, later)) {
                ::close(it->fd);
                it = clients.erase(it);
            } else {
                ++it;
            }
        }
        health_.clients_connected = clients.size();
    }
    for (Client& c : clients) ::close(c.fd);
    health_.clients_connected = 0;
}

} // namespace rfcam::daemon
