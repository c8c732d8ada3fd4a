// SPDX-License-Identifier: MIT
// Fair serving (issue 12, item 2): a client that pipelines requests and never reads stalls only itself.
//
// Two layers: RequestHandler on a fake clock and a fake frame (deterministic:
// the budget per message, one queued frame, newest wins, skipped, not_ready,
// encodings made once), then the daemon on loopback with a bursting client
// (another client's PING, a subscriber's frames, bounded memory, stop() and
// SIGTERM during the burst). No figure here is a benchmark: the bounds are
// generous (before the fix a PING took tens of seconds and stop() minutes).
#include "daemon.hpp"
#include "daemon_test_util.hpp"
#include "stream_client.hpp"
#include "stream_server.hpp"
#include "rfcam/camera/clock.hpp"

#include <atomic>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <fstream>
#include <mutex>
#include <thread>

#include <netinet/tcp.h>
#include <poll.h>
#include <sys/wait.h>

using namespace rfcam;
using namespace rfcam::daemon;

namespace {

constexpr std::uint64_t kMs = 1'000'000u;

std::shared_ptr<EdgeFrame> make_frame(std::uint64_t id, std::uint64_t published_ns, int w = 64, int h = 48) {
    auto f = std::make_shared<EdgeFrame>();
    f->labels.resize(w, h, 0);
    for (int x = 0; x < w; ++x) f->labels.data()[static_cast<std::size_t>(h / 2) * w + x] = 3; // one edge row
    f->confidence.resize(w, h, 0.5f);
    f->m1 = ColorImage(w, h);
    for (std::size_t i = 0; i < f->m1.pixels.size(); ++i) f->m1.pixels[i] = static_cast<std::uint8_t>(i * 7);
    f->meta.frame_id = id;
    f->meta.width = static_cast<std::uint16_t>(w);
    f->meta.height = static_cast<std::uint16_t>(h);
    f->meta.n_leds = 8;
    f->meta.published_ns = published_ns;
    f->interval_ns = 66 * kMs;
    return f;
}

std::vector<std::uint8_t> message(std::uint16_t type, std::uint32_t id, const std::vector<std::uint8_t>& payload = {}) {
    std::vector<std::uint8_t> m = dtest::header_bytes(proto::kMagic, 1, type, id, static_cast<std::uint32_t>(payload.size()));
    m.insert(m.end(), payload.begin(), payload.end());
    return m;
}

std::vector<std::uint8_t> options(std::uint8_t labels, std::uint8_t flags = 0, std::uint8_t m1 = proto::ENC_RAW) {
    std::vector<std::uint8_t> o;
    proto::put_frame_options(o, {labels, flags, m1});
    return o;
}

/// `bytes` worth of pipelined GET_FRAMEs (confidence + raw M1), ids from 1.
std::vector<std::uint8_t> get_frame_burst(std::size_t bytes) {
    std::vector<std::uint8_t> b;
    const auto o = options(proto::ENC_RAW, proto::OPT_CONFIDENCE | proto::OPT_M1);
    for (std::uint32_t id = 1; b.size() < bytes; ++id) {
        const auto m = message(proto::GET_FRAME, id, o);
        b.insert(b.end(), m.begin(), m.end());
    }
    return b;
}

std::uint16_t error_code(const proto::Message& m) {
    return m.payload.size() >= 2 ? static_cast<std::uint16_t>(m.payload[0] | (m.payload[1] << 8)) : 0;
}

/// Every message queued in c.out (not yet "sent"); fails the test on a malformed one.
std::vector<proto::Message> queued(const ClientState& c) {
    std::vector<proto::Message> all;
    std::size_t off = c.out_off;
    while (off < c.out.size()) {
        REQUIRE(c.out.size() - off >= proto::kHeaderBytes);
        proto::Message m;
        m.header = proto::get_header(c.out.data() + off);
        REQUIRE(m.header.magic == proto::kMagic);
        REQUIRE(c.out.size() - off - proto::kHeaderBytes >= m.header.payload_bytes);
        m.payload.assign(c.out.begin() + static_cast<std::ptrdiff_t>(off + proto::kHeaderBytes),
                         c.out.begin() + static_cast<std::ptrdiff_t>(off + proto::kHeaderBytes + m.header.payload_bytes));
        off += proto::kHeaderBytes + m.header.payload_bytes;
        all.push_back(std::move(m));
    }
    return all;
}

int count_type(const std::vector<proto::Message>& ms, std::uint16_t type) {
    int n = 0;
    for (const auto& m : ms) n += m.header.type == type ? 1 : 0;
    return n;
}

/// A RequestHandler without a socket: fake frame, fake clock, encodings on request.
struct Fixture {
    ServerSettings settings;
    Health health;
    std::shared_ptr<EdgeFrame> frame;
    bool encode_now = true; // false: requests are only counted (an encoder that has not run yet)
    int encode_requests = 0;
    int stop_after = -1; // the stop hook turns true after this many calls (-1 never)
    int stop_calls = 0;
    std::unique_ptr<RequestHandler> handler;
    Fixture() {
        RequestHandler::Hooks hooks;
        hooks.info = [] { return std::string("{\"protocol\": 1}"); };
        hooks.status = [] { return std::string("{\"healthy\": true}"); };
        hooks.latest = [this] { return frame; };
        hooks.encode = [this](const std::shared_ptr<EdgeFrame>& f, unsigned bits) {
            ++encode_requests;
            if (encode_now) encode(*f, bits);
        };
        hooks.stop = [this] { return stop_after >= 0 && stop_calls++ >= stop_after; };
        handler = std::make_unique<RequestHandler>(settings, health, std::move(hooks));
    }
    void feed(ClientState& c, const std::vector<std::uint8_t>& bytes) { c.in.insert(c.in.end(), bytes.begin(), bytes.end()); }
};

void read_all(ClientState& c) { c.sent(c.pending()); }

} // namespace

TEST_CASE("fairness: pipelined GET_FRAMEs from a client that never reads - one frame queued - the rest wait in its input") {
    Fixture fx;
    fx.frame = make_frame(1, 1000 * kMs);
    const std::size_t limit = fx.handler->input_limit();
    CHECK(limit >= proto::kHeaderBytes + fx.settings.max_request_bytes);
    std::size_t first_pending = 0;
    for (const std::size_t burst : {std::size_t{16384}, std::size_t{60000}, limit}) {
        CAPTURE(burst);
        ClientState c;
        fx.feed(c, get_frame_burst(burst));
        const std::size_t in0 = c.in.size();
        CHECK(fx.handler->process(c, 1001 * kMs) == RequestHandler::Stop::FrameBusy);
        const auto q = queued(c);
        REQUIRE(q.size() == 1); // one reply, the rest of the burst untouched
        CHECK(q[0].header.type == proto::EDGE_FRAME);
        CHECK(q[0].header.request_id == 1);
        CHECK(c.in.size() == in0 - 20);
        // Queued output does not grow with the burst.
        if (!first_pending) first_pending = c.pending();
        CHECK(c.pending() == first_pending);
        // Handling it again without reading changes nothing.
        for (int i = 0; i < 10; ++i) {
            fx.handler->process(c, 1002 * kMs);
            fx.handler->offer(c, fx.frame, 1002 * kMs);
        }
        CHECK(c.pending() == first_pending);
        CHECK(c.in.size() == in0 - 20);
        // The client reads its frame: exactly one more request is answered.
        read_all(c);
        fx.handler->process(c, 1003 * kMs);
        const auto q2 = queued(c);
        REQUIRE(q2.size() == 1);
        CHECK(q2[0].header.request_id == 2);
    }
}

TEST_CASE("fairness: the reply budget stops request handling per message - not per read") {
    Fixture fx;
    ClientState c;
    // PINGs with 4000-byte payloads, never read: fed as the server reads (up to input_limit()).
    const std::vector<std::uint8_t> ping = message(proto::PING, 7, std::vector<std::uint8_t>(4000, 0xab));
    RequestHandler::Stop why = RequestHandler::Stop::NeedInput;
    for (int round = 0; round < 1000 && why != RequestHandler::Stop::Budget; ++round) {
        while (c.in.size() + ping.size() <= fx.handler->input_limit()) fx.feed(c, ping);
        why = fx.handler->process(c, 0);
        REQUIRE(c.in.size() <= fx.handler->input_limit());
    }
    CHECK(why == RequestHandler::Stop::Budget);
    CHECK(c.pending() >= RequestHandler::kReplyBudget);
    CHECK(c.pending() < RequestHandler::kReplyBudget + ping.size()); // at most one reply past the budget
    const std::size_t in_before = c.in.size();
    CHECK(fx.handler->process(c, 0) == RequestHandler::Stop::Budget);
    CHECK(c.in.size() == in_before); // left in the input until the output drains
    read_all(c);
    CHECK(fx.handler->process(c, 0) != RequestHandler::Stop::Budget);
    CHECK(c.in.size() < in_before);
}

TEST_CASE("fairness: a turn handles a bounded number of messages - the stop flag is checked between messages") {
    Fixture fx;
    ClientState c;
    for (int i = 0; i < 200; ++i) fx.feed(c, message(proto::PING, static_cast<std::uint32_t>(i + 1)));
    CHECK(fx.handler->process(c, 0) == RequestHandler::Stop::Turn);
    CHECK(count_type(queued(c), proto::PONG) == RequestHandler::kMessagesPerTurn);
    read_all(c);
    fx.stop_after = 5; // stop() arrives after five messages
    fx.stop_calls = 0;
    CHECK(fx.handler->process(c, 0) == RequestHandler::Stop::Stopped);
    CHECK(count_type(queued(c), proto::PONG) == 5);
}

TEST_CASE("fairness: newest wins - one frame queued per subscriber - skipped agrees with clients.frames_skipped") {
    Fixture fx;
    ClientState c;
    fx.frame = make_frame(10, 0);
    fx.feed(c, message(proto::SUBSCRIBE, 42, options(proto::ENC_RLE)));
    fx.handler->process(c, 0);
    REQUIRE(count_type(queued(c), proto::OK) == 1);
    read_all(c);
    std::uint64_t skipped_fields = 0;
    // Frame 11: sent. 12..15 while it is unread: nothing more queued.
    fx.frame = make_frame(11, 10 * kMs);
    fx.handler->offer(c, fx.frame, 10 * kMs);
    auto q = queued(c);
    REQUIRE(q.size() == 1);
    CHECK(q[0].header.request_id == 42);
    for (std::uint64_t id = 12; id <= 15; ++id) {
        fx.frame = make_frame(id, id * kMs);
        fx.handler->offer(c, fx.frame, id * kMs);
        CHECK(count_type(queued(c), proto::EDGE_FRAME) == 1);
    }
    CHECK(fx.health.frames_skipped_clients == 3); // 12, 13, 14 can never be sent; 15 is next
    read_all(c);
    fx.handler->offer(c, fx.frame, 16 * kMs);
    q = queued(c);
    REQUIRE(q.size() == 1);
    proto::FrameMeta meta;
    std::vector<proto::Section> s;
    REQUIRE(proto::parse_edge_frame(q[0].payload, meta, s) == "");
    CHECK(meta.frame_id == 15);
    CHECK(meta.skipped == 3);
    skipped_fields += meta.skipped;
    // A frame the network thread never saw (two published between its turns) counts too.
    read_all(c);
    fx.frame = make_frame(18, 18 * kMs);
    fx.handler->offer(c, fx.frame, 18 * kMs);
    q = queued(c);
    REQUIRE(q.size() == 1);
    REQUIRE(proto::parse_edge_frame(q[0].payload, meta, s) == "");
    CHECK(meta.frame_id == 18);
    CHECK(meta.skipped == 2);
    skipped_fields += meta.skipped;
    CHECK(fx.health.frames_skipped_clients == skipped_fields);
    // A GET_FRAME reply is not a subscription frame: skipped 0, nothing counted.
    read_all(c);
    fx.feed(c, message(proto::GET_FRAME, 99, options(proto::ENC_RAW)));
    fx.handler->process(c, 18 * kMs);
    q = queued(c);
    REQUIRE(q.size() == 1);
    REQUIRE(proto::parse_edge_frame(q[0].payload, meta, s) == "");
    CHECK(q[0].header.request_id == 99);
    CHECK(meta.skipped == 0);
    CHECK(fx.health.frames_skipped_clients == skipped_fields);
}

TEST_CASE("fairness: a subscriber's output buffer is reused across frames - no reallocation per frame") {
    Fixture fx;
    ClientState c;
    fx.feed(c, message(proto::SUBSCRIBE, 1, options(proto::ENC_RAW, proto::OPT_CONFIDENCE | proto::OPT_M1)));
    fx.handler->process(c, 0);
    read_all(c);
    const std::uint8_t* data = nullptr;
    std::size_t capacity = 0;
    for (std::uint64_t id = 1; id <= 50; ++id) {
        fx.frame = make_frame(id, id * kMs);
        fx.handler->offer(c, fx.frame, id * kMs);
        REQUIRE(count_type(queued(c), proto::EDGE_FRAME) == 1);
        if (id == 2) data = c.out.data(), capacity = c.out.capacity();
        if (id > 2) {
            CHECK(c.out.data() == data);
            CHECK(c.out.capacity() == capacity);
        }
        // Read in two parts, a PONG queued between them: the buffer compacts, it does not grow.
        c.sent(c.pending() / 2);
        fx.feed(c, message(proto::PING, 5));
        fx.handler->process(c, id * kMs);
        read_all(c);
    }
    CHECK(capacity < 4 * (64 * 48 * 8 + 4096));
}

TEST_CASE("not_ready: GET_FRAME while capture is stalled answers not_ready - never the old frame as if fresh") {
    Fixture fx;
    fx.handler->set_stale_limit_ns(2000 * kMs, 5000 * kMs);
    fx.frame = make_frame(7, 1000 * kMs);
    ClientState c;
    fx.feed(c, message(proto::GET_FRAME, 1, options(proto::ENC_RLE)));
    fx.handler->process(c, 2500 * kMs); // 1.5 s old: fine
    auto q = queued(c);
    REQUIRE(q.size() == 1);
    CHECK(q[0].header.type == proto::EDGE_FRAME);
    read_all(c);
    fx.feed(c, message(proto::GET_FRAME, 2, options(proto::ENC_RLE)));
    fx.handler->process(c, 3500 * kMs); // 2.5 s old: stalled
    q = queued(c);
    REQUIRE(q.size() == 1);
    CHECK(q[0].header.type == proto::ERROR);
    CHECK(q[0].header.request_id == 2);
    CHECK(error_code(q[0]) == proto::E_NOT_READY);
    const std::string text(q[0].payload.begin() + 4, q[0].payload.end());
    CHECK(text.find("stalled") != std::string::npos);
    CHECK(fx.health.request_errors == 1);
    // The connection stays usable.
    read_all(c);
    fx.feed(c, message(proto::PING, 3));
    fx.handler->process(c, 3500 * kMs);
    CHECK(count_type(queued(c), proto::PONG) == 1);
    // A slow rig (frames 3 s apart) is not a stall.
    read_all(c);
    fx.frame->interval_ns = 3000 * kMs;
    fx.feed(c, message(proto::GET_FRAME, 4, options(proto::ENC_RLE)));
    fx.handler->process(c, 3500 * kMs);
    CHECK(count_type(queued(c), proto::EDGE_FRAME) == 1);
}

TEST_CASE("not_ready: GET_FRAME before the first frame waits for it - then not_ready after the first-frame wait") {
    Fixture fx;
    fx.handler->set_stale_limit_ns(2000 * kMs, 5000 * kMs);
    SUBCASE("the frame comes") {
        ClientState c;
        fx.feed(c, message(proto::GET_FRAME, 1));
        fx.handler->process(c, 0);
        CHECK(queued(c).empty());
        fx.frame = make_frame(1, 3000 * kMs);
        fx.handler->offer(c, fx.frame, 3000 * kMs);
        auto q = queued(c);
        REQUIRE(q.size() == 1);
        CHECK(q[0].header.type == proto::EDGE_FRAME);
        CHECK(q[0].header.request_id == 1);
    }
    SUBCASE("no frame comes") {
        ClientState c;
        fx.feed(c, message(proto::GET_FRAME, 1));
        fx.handler->process(c, 0);
        fx.handler->offer(c, nullptr, 4900 * kMs);
        CHECK(queued(c).empty());
        CHECK_FALSE(fx.handler->check_limits(c, 4900 * kMs)); // waiting is not idle
        fx.handler->offer(c, nullptr, 5100 * kMs);
        auto q = queued(c);
        REQUIRE(q.size() == 1);
        CHECK(q[0].header.type == proto::ERROR);
        CHECK(error_code(q[0]) == proto::E_NOT_READY);
        CHECK_FALSE(c.pending_get);
    }
}

TEST_CASE("encodings: made once per frame for every client off the handler - a GET_FRAME waits for its PNG") {
    Fixture fx;
    fx.encode_now = false;
    fx.frame = make_frame(3, 0);
    ClientState a, b;
    fx.feed(a, message(proto::GET_FRAME, 1, options(proto::ENC_PNG, proto::OPT_M1, proto::ENC_PNG)));
    fx.handler->process(a, 0);
    CHECK(queued(a).empty()); // not encoded yet: no reply, no encoding on this thread
    CHECK(fx.encode_requests == 1);
    CHECK(fx.frame->ready.load() == 0);
    CHECK(RequestHandler::needs(a) == (NEED_PNG | NEED_M1_PNG));
    // The encoder thread's work, then the next offer answers.
    CHECK(encode(*fx.frame, NEED_PNG | NEED_M1_PNG) == (NEED_PNG | NEED_M1_PNG));
    fx.handler->offer(a, fx.frame, 0);
    auto q = queued(a);
    REQUIRE(q.size() == 1);
    proto::DecodedFrame d;
    REQUIRE(proto::decode_edge_frame(q[0].payload, d) == "");
    CHECK(d.labels.width() == 64);
    CHECK(d.m1.pixels == fx.frame->m1.pixels);
    // A second client with the same options: served from the cache, nothing encoded again.
    const std::vector<std::uint8_t> png = fx.frame->png;
    fx.feed(b, message(proto::GET_FRAME, 1, options(proto::ENC_PNG, proto::OPT_M1, proto::ENC_PNG)));
    fx.handler->process(b, 0);
    CHECK(fx.encode_requests == 1);
    CHECK(count_type(queued(b), proto::EDGE_FRAME) == 1);
    CHECK(encode(*fx.frame, NEED_ALL) == NEED_RLE); // only what was never made
    CHECK(fx.frame->png == png);
}

TEST_CASE("encodings: slower than the frame rate - a PNG subscriber still gets frames - the newest encoded one") {
    Fixture fx;
    fx.encode_now = false;
    ClientState c;
    fx.frame = make_frame(1, 0);
    fx.feed(c, message(proto::SUBSCRIBE, 5, options(proto::ENC_PNG, proto::OPT_M1, proto::ENC_PNG)));
    fx.handler->process(c, 0);
    read_all(c);
    std::shared_ptr<EdgeFrame> encoded;
    std::uint64_t got = 0, last = 0, skipped = 0;
    // Each frame's PNGs are done only after the next frame is published.
    for (std::uint64_t id = 2; id <= 20; ++id) {
        const std::shared_ptr<EdgeFrame> prev = fx.frame;
        fx.frame = make_frame(id, id * 66 * kMs);
        encode(*prev, NEED_PNG | NEED_M1_PNG);
        encoded = prev;
        fx.handler->offer(c, fx.frame, id * 66 * kMs, encoded);
        for (const auto& m : queued(c)) {
            if (m.header.type != proto::EDGE_FRAME) continue;
            proto::DecodedFrame d;
            REQUIRE(proto::decode_edge_frame(m.payload, d) == "");
            CHECK(d.meta.frame_id > last);
            last = d.meta.frame_id;
            skipped += d.meta.skipped;
            ++got;
        }
        read_all(c);
    }
    CHECK(got == 18); // frames 2..19: each one period late (when its PNGs are done), none lost
    CHECK(last == 19);
    CHECK(skipped == fx.health.frames_skipped_clients);
}

TEST_CASE("fan-out first: the after-fan-out hook runs once every subscriber has the frame - PNG subscribers still get theirs") {
    // Whatever the frame wakes besides the network thread (the PNG encoder, the
    // HTTP view, the pose worker) would compete with its sends for a CPU: they
    // are handed the frame after it went to every TCP subscriber.
    ServerSettings settings;
    settings.bind = "127.0.0.1";
    settings.port = 0;
    Health health;
    StreamServer server(settings, health, [] { return std::string("{}"); }, [] { return std::string("{}"); });
    constexpr int kSubs = 8;
    std::vector<std::unique_ptr<proto::StreamClient>> subs;
    std::mutex m;
    std::vector<std::uint64_t> handed;   // frame ids, in hook order
    std::vector<int> subscribers_ready;  // per hook call: subscribers whose socket already holds an EDGE_FRAME
    server.set_after_fanout([&](const std::shared_ptr<EdgeFrame>& f) {
        int ready = 0;
        for (int i = 0; i < kSubs; ++i) {
            std::uint8_t h[proto::kHeaderBytes];
            const ssize_t n = ::recv(subs[static_cast<std::size_t>(i)]->fd(), h, sizeof h, MSG_PEEK | MSG_DONTWAIT);
            if (n == static_cast<ssize_t>(sizeof h) && proto::get_header(h).type == proto::EDGE_FRAME) ++ready;
        }
        std::lock_guard lock(m);
        handed.push_back(f->meta.frame_id);
        subscribers_ready.push_back(ready);
    });
    REQUIRE(server.start() == 0);
    for (int i = 0; i <= kSubs; ++i) { // kSubs RLE subscribers, then one with M1 as PNG
        subs.push_back(std::make_unique<proto::StreamClient>());
        REQUIRE(subs.back()->connect("127.0.0.1", server.port()) == "");
        subs.back()->send(proto::SUBSCRIBE, i < kSubs ? options(proto::ENC_RLE) : options(proto::ENC_RLE, proto::OPT_M1, proto::ENC_PNG));
        proto::Message ok;
        REQUIRE(subs.back()->read(ok, 3000) == "");
        REQUIRE(ok.header.type == proto::OK);
    }
    // Published once the server knows what its clients want (a SUBSCRIBE is answered after it is noted).
    for (std::uint64_t id = 1; id <= 3; ++id) {
        std::size_t before = 0;
        {
            std::lock_guard lock(m);
            before = handed.size();
        }
        server.publish(make_frame(id, camera::boottime_ns()));
        for (int k = 0; k < 300; ++k) {
            {
                std::lock_guard lock(m);
                if (handed.size() > before) break;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        // Every subscriber's frame read, so the next check starts from empty sockets.
        for (int i = 0; i < kSubs; ++i) {
            proto::Message f;
            REQUIRE(subs[static_cast<std::size_t>(i)]->read(f, 3000) == "");
            CHECK(f.header.type == proto::EDGE_FRAME);
        }
        proto::Message png; // the PNG subscriber's frame: made after the fan-out, still delivered
        REQUIRE(subs[kSubs]->read(png, 5000) == "");
        REQUIRE(png.header.type == proto::EDGE_FRAME);
        proto::DecodedFrame d;
        REQUIRE(proto::decode_edge_frame(png.payload, d) == "");
        CHECK(d.meta.frame_id == id);
        CHECK(d.m1.width == 64);
    }
    server.stop();
    REQUIRE(handed.size() == 3);
    for (std::size_t i = 0; i < handed.size(); ++i) {
        CHECK(handed[i] == i + 1);
        CHECK(subscribers_ready[i] == kSubs);
    }
}

// ---------------------------------------------------------------- the daemon on loopback

namespace {

using dtest::start_daemon;

long rss_kib() {
    std::ifstream in("/proc/self/status");
    for (std::string line; std::getline(in, line);)
        if (line.rfind("VmRSS:", 0) == 0) return std::stol(line.substr(6));
    return 0;
}

/// A client that never reads and sends pipelined GET_FRAMEs (confidence + raw
/// M1) as fast as the socket takes them, 16 KiB at a time, until stopped.
class Burster {
public:
    explicit Burster(int port) {
        fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
        int small = 4096; // a small window: the server's output stays in the server
        setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_port = htons(static_cast<std::uint16_t>(port));
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        REQUIRE(::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
        thread_ = std::thread([this] {
            const std::vector<std::uint8_t> burst = get_frame_burst(16384);
            std::size_t off = 0;
            while (!stop_) {
                const ssize_t n = ::send(fd_, burst.data() + off, burst.size() - off, MSG_NOSIGNAL | MSG_DONTWAIT);
                if (n > 0) {
                    sent_ += static_cast<std::uint64_t>(n);
                    off = (off + static_cast<std::size_t>(n)) % burst.size();
                } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR)) {
                    std::this_thread::sleep_for(std::chrono::milliseconds(1));
                } else {
                    break;
                }
            }
        });
    }
    ~Burster() {
        stop_ = true;
        thread_.join();
        ::close(fd_);
    }
    [[nodiscard]] std::uint64_t sent() const { return sent_; }

private:
    int fd_ = -1;
    std::atomic<bool> stop_{false};
    std::atomic<std::uint64_t> sent_{0};
    std::thread thread_;
};

} // namespace

TEST_CASE("fairness: a never-reading client bursting GET_FRAMEs - another client's PING answered - a subscriber gets frames - memory bounded") {
    auto d = start_daemon("send_timeout_ms = 60000\n");
    const int port = d->port();
    proto::StreamClient sub, pinger;
    REQUIRE(sub.connect("127.0.0.1", port) == "");
    REQUIRE(pinger.connect("127.0.0.1", port) == "");
    sub.send(proto::SUBSCRIBE, options(proto::ENC_RLE));
    // Subscribed and the first frame in (the daemon is running).
    proto::Message m;
    for (int i = 0; i < 50 && m.header.type != proto::EDGE_FRAME; ++i) REQUIRE(sub.read(m, 5000) == "");
    REQUIRE(m.header.type == proto::EDGE_FRAME);

    std::atomic<bool> done{false};
    std::atomic<int> frames{0};
    std::thread reader([&] {
        while (!done) {
            proto::Message f;
            if (sub.read(f, 200).empty() && f.header.type == proto::EDGE_FRAME) ++frames;
        }
    });
    const long rss0 = rss_kib();
    const std::uint64_t sent0 = d->health().frames_sent, published0 = d->health().frames_published;
    double worst_ping_ms = 0;
    std::uint64_t burst_bytes = 0;
    {
        Burster burst(port);
        std::this_thread::sleep_for(std::chrono::milliseconds(300)); // the burst is queued in the server
        for (int i = 0; i < 10; ++i) {
            const auto t0 = std::chrono::steady_clock::now();
            const std::uint32_t id = pinger.send(proto::PING, {9, 8, 7});
            proto::Message pong;
            REQUIRE(pinger.read(pong, 5000) == "");
            CHECK(pong.header.type == proto::PONG);
            CHECK(pong.header.request_id == id);
            worst_ping_ms = std::max(worst_ping_ms, std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
            std::this_thread::sleep_for(std::chrono::milliseconds(150));
        }
        burst_bytes = burst.sent();
    }
    done = true;
    reader.join();
    const std::uint64_t published = d->health().frames_published - published0;
    const std::uint64_t sent = d->health().frames_sent - sent0;
    const long growth_kib = rss_kib() - rss0;
    INFO("burst bytes " << burst_bytes << ", published " << published << ", frames to the subscriber " << frames
                        << ", frames sent " << sent << ", RSS growth " << growth_kib << " KiB, worst PING "
                        << worst_ping_ms << " ms; " << d->status_json());
    CHECK(burst_bytes >= 16384);     // the burst was sent (it is at least 800 GET_FRAMEs)
    CHECK(worst_ping_ms < 1000.0);   // tens of seconds before the fix
    CHECK(published >= 2);
    CHECK(frames >= static_cast<int>(published) / 2); // the subscriber keeps getting frames
    CHECK(sent <= static_cast<std::uint64_t>(frames) + 32); // the burst got a few frames, not one per request
    CHECK(growth_kib < 64 * 1024); // hundreds of MB before the fix
}

TEST_CASE("fairness: stop() during a burst returns quickly") {
    auto d = start_daemon("send_timeout_ms = 60000\n");
    Burster a(d->port()), b(d->port());
    std::this_thread::sleep_for(std::chrono::milliseconds(700));
    const auto t0 = std::chrono::steady_clock::now();
    d->stop();
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    CHECK(s < 2.0);
}

#ifdef RFCAMD_PATH
TEST_CASE("fairness: SIGTERM during a burst ends rfcamd within 2 s - exit status 0") {
    const std::string dir = "/tmp/rfcamd-fair-" + std::to_string(::getpid());
    std::system(("mkdir -p " + dir).c_str());
    const int port = 20000 + (::getpid() + 7919) % 20000;
    const std::string cfg = dir + "/sim.toml";
    std::ofstream(cfg) << dtest::sim_config(320, 240, 20.0, port, "send_timeout_ms = 60000\n");
    const pid_t pid = dtest::spawn_rfcamd(cfg, dir + "/log.txt");
    REQUIRE(pid > 0);
    proto::StreamClient probe;
    std::string err = "not tried";
    for (int i = 0; i < 100 && !err.empty(); ++i) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        err = probe.connect("127.0.0.1", port, 500);
    }
    if (!err.empty()) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
        FAIL(err << "\n" << dtest::slurp(dir + "/log.txt"));
    }
    int status = -1;
    double seconds = 99;
    {
        Burster burst(port);
        std::this_thread::sleep_for(std::chrono::milliseconds(700));
        const auto t0 = std::chrono::steady_clock::now();
        ::kill(pid, SIGTERM);
        for (int i = 0; i < 500; ++i) { // up to 5 s, then SIGKILL (what systemd does)
            if (::waitpid(pid, &status, WNOHANG) == pid) {
                seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                break;
            }
            std::this_thread::sleep_for(std::chrono::milliseconds(10));
        }
        if (seconds > 5) {
            ::kill(pid, SIGKILL);
            ::waitpid(pid, &status, 0);
        }
    }
    INFO(dtest::slurp(dir + "/log.txt"));
    CHECK(seconds < 2.0);
    CHECK(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 0);
    std::system(("rm -rf " + dir).c_str());
}
#endif
