// SPDX-License-Identifier: MIT
// The TCP stream server: many clients on one poll() thread, newest frame only, slow clients skip.
//
// Each client has one output buffer (grown geometrically, reused) and at most
// one frame queued in it: a subscriber is handed the newest frame when the
// previous one has left its buffer; the ones in between are skipped (and
// counted), so a client that reads slowly or not at all costs the others
// nothing and the pipeline never waits. Requests are handled one message at a
// time within a per-client budget (queued reply bytes, one frame at a time,
// messages per turn), so a client that pipelines requests and never reads
// stalls only itself; the stop flag is checked between messages. Encodings
// (RLE, PNG) are made once per frame off the network thread: RLE by the
// publishing thread, PNG by the server's encoder thread, cached in the frame.
// Limits: request size, idle time (no request while not subscribed), send
// stall time, client count; optional shared token (HELLO first).
//
// The protocol side of a connection (framing, handlers, budget, frame
// offers, timeouts) is RequestHandler, over a ClientState and a clock passed
// in: no socket, so tests and the fuzz target drive it directly.
#pragma once

#include "config.hpp"
#include "edge_frame.hpp"
#include "health.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

namespace rfcam::daemon {

/// One connection's protocol state: bytes in, replies out, subscription.
struct ClientState {
    std::string peer;
    std::vector<std::uint8_t> in;  // received, not yet handled (bounded: RequestHandler::input_limit())
    std::vector<std::uint8_t> out; // queued replies, whole messages; out[out_off..] not yet sent
    std::size_t out_off = 0;
    std::size_t frame_end = 0; // end of the last EDGE_FRAME in `out`; one is queued while frame_end > out_off
    bool authed = false;
    bool subscribed = false;
    std::uint32_t subscribe_id = 0;
    proto::FrameOptions sub_options;
    std::uint64_t counted_upto = 0;   // subscription: newest frame id sent to it or counted as skipped
    std::uint32_t skipped_since = 0;  // subscription: frames counted as skipped since its previous frame
    bool pending_get = false;         // a GET_FRAME waiting (first frame, or its encoding)
    std::uint32_t pending_get_id = 0;
    std::uint64_t pending_get_ns = 0; // when it was asked
    proto::FrameOptions get_options;
    std::uint64_t last_request_ns = 0;
    std::uint64_t last_progress_ns = 0;
    bool closing = false; // close once `out` is flushed
    bool admin = false;   // the slot above max_clients: HELLO, GET_INFO, GET_STATUS and PING only

    [[nodiscard]] std::size_t pending() const { return out.size() - out_off; }
    [[nodiscard]] bool frame_queued() const { return frame_end > out_off; }
    /// `n` bytes of `out` were sent: advances, and reuses the buffer once drained.
    void sent(std::size_t n);
    /// Drops everything queued (the connection is gone).
    void discard_output();
};

/// The protocol side of the server for one connection at a time, without a
/// socket: request framing, the handlers, the per-client budget, frame offers
/// and the timeouts. Every time is a CLOCK_BOOTTIME-like `now_ns` passed in.
class RequestHandler {
public:
    struct Hooks {
        std::function<std::string()> info, status;            // INFO and STATUS JSON
        std::function<std::shared_ptr<EdgeFrame>()> latest;   // the newest published frame, or null
        std::function<void(const std::shared_ptr<EdgeFrame>&, unsigned bits)> encode; // ask for encodings (async)
        std::function<bool()> stop;                            // checked between messages (may be empty)
    };
    /// GET_POSES's answer: error 0 and the POSES JSON, or an ERROR code and message.
    struct PosesReply {
        std::uint16_t error = 0;
        std::string text;
    };
    using PosesFn = std::function<PosesReply()>;
    /// Queued reply bytes above which no more requests of a client are handled (until it reads).
    static constexpr std::size_t kReplyBudget = 1 << 20;
    /// Messages handled per client per turn (the others get their turn).
    static constexpr int kMessagesPerTurn = 64;
    /// Why process() returned.
    enum class Stop { NeedInput, Closing, Budget, FrameBusy, Turn, Stopped };

    RequestHandler(const ServerSettings& settings, Health& health, Hooks hooks);

    /// A GET_FRAME whose newest frame is older than `stale_ns` (and than 4
    /// of the intervals before it), or that waited `first_wait_ns` for the
    /// first frame, is answered ERROR not_ready. 0: never.
    void set_stale_limit_ns(std::uint64_t stale_ns, std::uint64_t first_wait_ns) {
        stale_ns_ = stale_ns;
        first_ns_ = first_wait_ns;
    }
    [[nodiscard]] std::uint64_t stale_limit_ns() const { return stale_ns_; }
    /// Who answers GET_POSES (never blocks: it copies a finished result); unset: ERROR disabled.
    void set_poses(PosesFn fn) { poses_ = std::move(fn); }
    /// Most bytes kept in ClientState::in (a whole request always fits).
    [[nodiscard]] std::size_t input_limit() const;

    /// Handles the whole messages in c.in, in order, one at a time, until a
    /// budget stops it (see Stop); what is not handled stays in c.in.
    Stop process(ClientState& c, std::uint64_t now_ns);
    /// Offers the newest frame: answers a waiting GET_FRAME, and sends a
    /// subscriber the frame if none is queued to it (else counts skipped ones).
    /// `encoded`: the newest frame the encoder finished, sent instead of
    /// `latest` to a client whose encoding of `latest` is not made yet (so an
    /// encoding slower than the frame rate still delivers frames).
    void offer(ClientState& c, const std::shared_ptr<EdgeFrame>& latest, std::uint64_t now_ns,
               const std::shared_ptr<EdgeFrame>& encoded = nullptr);
    /// Idle and send-stall limits (ERROR timeout, then closing). True: drop the connection now.
    bool check_limits(ClientState& c, std::uint64_t now_ns);
    /// The encodings the connection's subscription or waiting GET_FRAME needs.
    [[nodiscard]] static unsigned needs(const ClientState& c);

private:
    bool handle(ClientState& c, const proto::Header& h, std::span<const std::uint8_t> payload, std::uint64_t now_ns);
    /// Tries to answer c's waiting GET_FRAME with `latest`.
    void serve_get(ClientState& c, const std::shared_ptr<EdgeFrame>& latest, std::uint64_t now_ns,
                   const std::shared_ptr<EdgeFrame>& encoded);
    /// True when `f` carries the encodings `o` needs (else asks for them).
    bool ready_for(const std::shared_ptr<EdgeFrame>& f, const proto::FrameOptions& o);
    /// `latest` when ready for `o`, else `encoded` when it is older and ready, else null.
    std::shared_ptr<EdgeFrame> pick(const std::shared_ptr<EdgeFrame>& latest, const std::shared_ptr<EdgeFrame>& encoded,
                                    const proto::FrameOptions& o);
    void queue_frame(ClientState& c, const EdgeFrame& f, const proto::FrameOptions& o, std::uint32_t request_id,
                     std::uint32_t skipped);
    void reply_json(ClientState& c, std::uint16_t type, std::uint32_t id, const std::string& json);
    void error(ClientState& c, std::uint32_t id, std::uint16_t code, const std::string& msg, bool fatal);

    const ServerSettings& settings_;
    Health& health_;
    Hooks hooks_;
    std::uint64_t stale_ns_ = 0, first_ns_ = 0;
    PosesFn poses_;
};

class StreamServer {
public:
    using JsonFn = std::function<std::string()>;
    StreamServer(const ServerSettings& settings, Health& health, JsonFn info, JsonFn status);
    ~StreamServer();

    /// Binds and listens, starts the network and encoder threads. 0 or a negative errno (error()).
    int start();
    void stop();
    /// Makes `frame` the newest; the network thread sends it to subscribers.
    /// Makes the RLE labels first when a client wants them (on the calling
    /// thread). Only the network thread is woken: once it has offered the
    /// frame to every client, it hands PNG work to the encoder thread and
    /// calls the after-fan-out hook, so nothing woken for the frame competes
    /// for a CPU with its sends.
    void publish(std::shared_ptr<EdgeFrame> frame);
    using FrameFn = std::function<void(const std::shared_ptr<EdgeFrame>&)>;
    /// Called on the network thread with each new frame after its fan-out (before start()).
    void set_after_fanout(FrameFn fn) { after_fanout_ = std::move(fn); }
    /// See RequestHandler::set_stale_limit_ns (before start()).
    void set_stale_limit_ns(std::uint64_t stale_ns, std::uint64_t first_wait_ns) {
        handler_.set_stale_limit_ns(stale_ns, first_wait_ns);
    }
    /// See RequestHandler::set_poses (before start()).
    void set_poses(RequestHandler::PosesFn fn) { handler_.set_poses(std::move(fn)); }
    [[nodiscard]] int port() const { return port_; }
    [[nodiscard]] const std::string& error() const { return error_; }

private:
    struct Client;
    void loop();
    void encoder_loop();
    void request_encoding(const std::shared_ptr<EdgeFrame>& f, unsigned bits);
    bool read_client(Client& c);
    bool flush(Client& c);
    void wake();
    std::shared_ptr<EdgeFrame> latest();

    ServerSettings settings_;
    Health& health_;
    RequestHandler handler_;
    int listen_fd_ = -1;
    int wake_fd_ = -1;
    int port_ = 0;
    std::thread thread_;
    std::atomic<bool> stop_{false};
    std::mutex latest_mutex_;
    std::shared_ptr<EdgeFrame> latest_;
    std::shared_ptr<EdgeFrame> encoded_; // the newest frame the encoder thread finished (under latest_mutex_)
    std::shared_ptr<EdgeFrame> handoff_; // published, not yet handed on after its fan-out (under latest_mutex_)
    FrameFn after_fanout_;
    std::atomic<unsigned> demand_{0}; // encodings the clients want (set by the network thread)
    // The encoder thread: the newest frame's PNG work (newest wins).
    std::thread encoder_;
    std::mutex enc_mutex_;
    std::condition_variable enc_cv_;
    std::shared_ptr<EdgeFrame> enc_frame_;
    unsigned enc_bits_ = 0;
    std::string error_;
};

} // namespace rfcam::daemon
