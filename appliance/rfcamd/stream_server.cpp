// SPDX-License-Identifier: MIT
// The TCP stream server: many clients on one poll() thread, newest frame only, slow clients skip.
#include "stream_server.hpp"

#include <algorithm>

#include "log.hpp"
#include "rfcam/camera/clock.hpp"

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <list>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/socket.h>
#include <unistd.h>

namespace rfcam::daemon {

namespace {
constexpr std::size_t kMaxPendingReplyBytes = 1 << 20; // stop reading a client that does not drain its replies
}

struct StreamServer::Client {
    int fd = -1;
    std::string peer;
    std::vector<std::uint8_t> in;
    std::vector<std::uint8_t> out;
    std::size_t out_off = 0;
    bool authed = false;
    bool subscribed = false;
    std::uint32_t subscribe_id = 0;
    proto::FrameOptions sub_options;
    bool pending_get = false; // GET_FRAME before the first frame: answered when it comes
    std::uint32_t pending_get_id = 0;
    proto::FrameOptions get_options;
    std::uint64_t last_frame_id = 0;
    std::uint64_t last_offered_id = 0; // newest frame already counted as skipped
    std::uint64_t last_request_ns = 0;
    std::uint64_t last_progress_ns = 0;
    bool closing = false; // close once `out` is flushed
    bool admin = false;   // the slot above max_clients: HELLO, GET_INFO, GET_STATUS and PING only
    [[nodiscard]] std::size_t pending() const { return out.size() - out_off; }
};

StreamServer::StreamServer(const ServerSettings& settings, Health& health, JsonFn info, JsonFn status)
    : settings_(settings), health_(health), info_(std::move(info)), status_(std::move(status)) {}

StreamServer::~StreamServer() { stop(); }

int StreamServer::start() {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (listen_fd_ < 0) {
        error_ = std::string("server: socket: ") + std::strerror(errno);
        return -errno;
    }
    int one = 1;
    setsockopt(listen_fd_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(settings_.port));
    inet_pton(AF_INET, settings_.bind.c_str(), &a.sin_addr);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 || ::listen(listen_fd_, 128) < 0) {
        const int e = errno;
        error_ = "server: cannot listen on " + settings_.bind + ":" + std::to_string(settings_.port) + ": " + std::strerror(e);
        ::close(listen_fd_);
        listen_fd_ = -1;
        return -e;
    }
    socklen_t len = sizeof a;
    getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
    wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    stop_ = false;
    thread_ = std::thread([this] { loop(); });
    RFCAM_LOG(Server, Info) << "listening on " << settings_.bind << ":" << port_;
    return 0;
}

void StreamServer::stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    std::uint64_t one = 1;
    [[maybe_unused]] auto n = ::write(wake_fd_, &one, sizeof one);
    thread_.join();
    ::close(listen_fd_);
    ::close(wake_fd_);
    listen_fd_ = wake_fd_ = -1;
}

void StreamServer::publish(std::shared_ptr<EdgeFrame> frame) {
    {
        std::lock_guard lock(latest_mutex_);
        latest_ = std::move(frame);
    }
    std::uint64_t one = 1;
    [[maybe_unused]] auto n = ::write(wake_fd_, &one, sizeof one);
}

void StreamServer::reply_json(Client& c, std::uint16_t type, std::uint32_t id, const std::string& json) {
    proto::Header h;
    h.type = type;
    h.request_id = id;
    h.payload_bytes = static_cast<std::uint32_t>(json.size());
    proto::put_header(c.out, h);
    c.out.insert(c.out.end(), json.begin(), json.end());
}

void StreamServer::queue_frame(Client& c, const std::shared_ptr<EdgeFrame>& f, std::uint32_t request_id) {
    const proto::FrameOptions& o = c.subscribed && request_id == c.subscribe_id ? c.sub_options : c.get_options;
    EdgeFrame& e = *f;
    std::span<const std::uint8_t> labels(e.labels.data(), static_cast<std::size_t>(e.labels.width()) * e.labels.height());
    if (o.label_encoding == proto::ENC_RLE) {
        if (!e.have_rle) proto::rle_encode(labels, e.rle), e.have_rle = true;
        labels = e.rle;
    } else if (o.label_encoding == proto::ENC_PNG) {
        if (!e.have_png) e.have_png = proto::png_encode_gray(e.labels.view(), e.png).empty();
        labels = e.png;
    }
    std::span<const std::uint8_t> conf;
    if ((o.flags & proto::OPT_CONFIDENCE) && e.confidence.width() > 0)
        conf = {reinterpret_cast<const std::uint8_t*>(e.confidence.data()),
                static_cast<std::size_t>(e.confidence.width()) * e.confidence.height() * sizeof(float)};
    std::span<const std::uint8_t> m1;
    std::uint8_t m1_enc = proto::ENC_RAW;
    if ((o.flags & proto::OPT_M1) && e.m1.width > 0) {
        if (o.m1_encoding == proto::ENC_PNG) {
            if (!e.have_m1_png) e.have_m1_png = proto::png_encode_rgb(e.m1, e.m1_png).empty();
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
    meta.skipped = c.last_frame_id && meta.frame_id > c.last_frame_id + 1
                       ? static_cast<std::uint32_t>(meta.frame_id - c.last_frame_id - 1)
                       : 0;
    c.last_frame_id = meta.frame_id;
    proto::Header h;
    h.type = proto::EDGE_FRAME;
    h.request_id = request_id;
    h.payload_bytes = static_cast<std::uint32_t>(payload);
    if (c.out_off == c.out.size()) c.out.clear(), c.out_off = 0;
    c.out.reserve(c.out.size() + proto::kHeaderBytes + payload);
    proto::put_header(c.out, h);
    proto::put_frame_meta(c.out, meta, sections);
    proto::put_section(c.out, proto::SEC_LABELS, o.label_encoding, labels);
    if (!conf.empty()) proto::put_section(c.out, proto::SEC_CONFIDENCE, proto::ENC_RAW, conf);
    if (!m1.empty()) proto::put_section(c.out, proto::SEC_M1, m1_enc, m1);
    ++health_.frames_sent;
}

bool StreamServer::handle(Client& c, const proto::Header& h, std::span<const std::uint8_t> payload) {
    auto error = [&](std::uint16_t code, const std::string& msg, bool fatal) {
        ++health_.request_errors;
        proto::put_error(c.out, h.request_id, code, msg);
        if (fatal) c.closing = true;
        RFCAM_LOG(Server, Debug) << c.peer << ": " << proto::error_name(code) << ": " << msg;
        return !fatal;
    };
    if (!settings_.token.empty() && !c.authed && h.type != proto::HELLO)
        return error(proto::E_UNAUTHORIZED, "send HELLO with the token first", true);
    if (c.admin && h.type != proto::HELLO && h.type != proto::GET_INFO && h.type != proto::GET_STATUS &&
        h.type != proto::PING)
        return error(proto::E_BUSY,
                     "too many clients (limit " + std::to_string(settings_.max_clients) +
                         "): this connection may ask for INFO, STATUS and PING only",
                     true);
    switch (h.type) {
    case proto::HELLO: {
        if (payload.size() < 4) return error(proto::E_BAD_PAYLOAD, "HELLO needs u16 version, u16 token_len", false);
        const std::size_t tl = payload[2] | (payload[3] << 8);
        if (payload.size() != 4 + tl) return error(proto::E_BAD_PAYLOAD, "HELLO token length disagrees with the payload", false);
        const std::string token(payload.begin() + 4, payload.end());
        if (!settings_.token.empty() && token != settings_.token) return error(proto::E_UNAUTHORIZED, "wrong token", true);
        c.authed = true;
        reply_json(c, proto::HELLO_REPLY, h.request_id, "{\"protocol\": 1, \"server\": \"rfcamd\"}");
        return true;
    }
    case proto::GET_INFO:
        reply_json(c, proto::INFO, h.request_id, info_());
        return true;
    case proto::GET_STATUS:
        reply_json(c, proto::STATUS, h.request_id, status_());
        return true;
    case proto::PING: {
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
        if (auto e = proto::parse_frame_options(payload, o); !e.empty()) return error(proto::E_BAD_PAYLOAD, e, false);
        std::shared_ptr<EdgeFrame> latest;
        {
            std::lock_guard lock(latest_mutex_);
            latest = latest_;
        }
        if (h.type == proto::SUBSCRIBE) {
            c.subscribed = true;
            c.subscribe_id = h.request_id;
            c.sub_options = o;
            c.last_frame_id = latest ? latest->meta.frame_id : 0; // from the next new frame on
            reply_json(c, proto::OK, h.request_id, "");
            return true;
        }
        c.get_options = o;
        if (latest) {
            const bool sub = c.subscribed;
            c.subscribed = false; // use get_options for this one
            const std::uint64_t keep = c.last_frame_id;
            queue_frame(c, latest, h.request_id);
            c.last_frame_id = sub ? keep : c.last_frame_id;
            c.subscribed = sub;
        } else {
            c.pending_get = true;
            c.pending_get_id = h.request_id;
        }
        return true;
    }
    case proto::UNSUBSCRIBE:
        c.subscribed = false;
        reply_json(c, proto::OK, h.request_id, "");
        return true;
    default:
        return error(proto::E_UNKNOWN_TYPE, "unknown message type " + std::to_string(h.type), false);
    }
}

bool StreamServer::read_client(Client& c) {
    std::uint8_t buf[16384];
    for (int rounds = 0; rounds < 16; ++rounds) {
        const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
        if (n == 0) return false;
        if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
        c.in.insert(c.in.end(), buf, buf + n);
        std::size_t off = 0;
        while (c.in.size() - off >= proto::kHeaderBytes && !c.closing) {
            const proto::Header h = proto::get_header(c.in.data() + off);
            if (h.magic != proto::kMagic) {
                ++health_.request_errors;
                proto::put_error(c.out, h.request_id, proto::E_BAD_MAGIC, "not an rfcam message (bad magic)");
                c.closing = true;
                break;
            }
            if (h.version != proto::kVersion) {
                ++health_.request_errors;
                proto::put_error(c.out, h.request_id, proto::E_BAD_VERSION,
                                 "protocol version " + std::to_string(h.version) + " unsupported (server speaks 1)");
                c.closing = true;
                break;
            }
            if (h.payload_bytes > settings_.max_request_bytes) {
                ++health_.request_errors;
                proto::put_error(c.out, h.request_id, proto::E_TOO_LARGE,
                                 "request payload " + std::to_string(h.payload_bytes) + " bytes exceeds the limit of " +
                                     std::to_string(settings_.max_request_bytes));
                c.closing = true;
                break;
            }
            if (c.in.size() - off < proto::kHeaderBytes + h.payload_bytes) break; // wait for the rest
            c.last_request_ns = camera::boottime_ns();
            handle(c, h, {c.in.data() + off + proto::kHeaderBytes, h.payload_bytes});
            off += proto::kHeaderBytes + h.payload_bytes;
        }
        c.in.erase(c.in.begin(), c.in.begin() + static_cast<std::ptrdiff_t>(std::min(off, c.in.size())));
        if (c.closing || c.pending() > kMaxPendingReplyBytes) return true;
    }
    return true;
}

bool StreamServer::flush(Client& c) {
    while (c.pending() > 0) {
        const ssize_t n = ::send(c.fd, c.out.data() + c.out_off, c.pending(), MSG_NOSIGNAL | MSG_DONTWAIT);
        if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK || errno == EINTR;
        c.out_off += static_cast<std::size_t>(n);
        c.last_progress_ns = camera::boottime_ns();
    }
    c.out.clear();
    c.out_off = 0;
    return true;
}

void StreamServer::loop() {
    std::list<Client> clients;
    std::vector<pollfd> fds;
    std::vector<Client*> polled;
    std::uint64_t sent_frame_id = 0;
    while (!stop_) {
        fds.clear();
        polled.clear();
        fds.push_back({listen_fd_, POLLIN, 0});
        fds.push_back({wake_fd_, POLLIN, 0});
        for (Client& c : clients) {
            short ev = 0;
            if (!c.closing && c.pending() <= kMaxPendingReplyBytes) ev |= POLLIN;
            if (c.pending() > 0) ev |= POLLOUT;
            fds.push_back({c.fd, ev, 0});
            polled.push_back(&c);
        }
        const int r = ::poll(fds.data(), fds.size(), 100);
        if (r < 0 && errno != EINTR) {
            RFCAM_LOG(Server, Error) << "poll: " << std::strerror(errno);
            break;
        }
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
        for (std::size_t i = 0; i < polled.size(); ++i) {
            Client& c = *polled[i];
            const short re = fds[i + 2].revents;
            bool alive = true;
            if (re & (POLLERR | POLLNVAL)) alive = false;
            if (alive && (re & (POLLIN | POLLHUP))) alive = read_client(c);
            if (alive && (re & POLLOUT)) alive = flush(c);
            if (!alive) c.closing = true, c.out.clear(), c.out_off = 0;
        }
        // New frame: to every subscriber whose buffer has drained (the others skip it).
        std::shared_ptr<EdgeFrame> latest;
        {
            std::lock_guard lock(latest_mutex_);
            latest = latest_;
        }
        for (Client& c : clients) {
            if (c.closing || !latest) continue;
            // A subscriber still sending an older frame skips the new one (counted once per frame).
            if (c.subscribed && c.pending() > 0 && latest->meta.frame_id > std::max(c.last_frame_id, c.last_offered_id)) {
                health_.frames_skipped_clients += latest->meta.frame_id - std::max(c.last_frame_id, c.last_offered_id);
                c.last_offered_id = latest->meta.frame_id;
            }
            if (c.pending_get && c.pending() == 0) {
                c.pending_get = false;
                const bool sub = c.subscribed;
                c.subscribed = false;
                const std::uint64_t keep = c.last_frame_id;
                queue_frame(c, latest, c.pending_get_id);
                c.subscribed = sub;
                if (sub) c.last_frame_id = keep;
            }
            if (c.subscribed && c.pending() == 0 && latest->meta.frame_id > c.last_frame_id)
                queue_frame(c, latest, c.subscribe_id);
            if (c.pending() > 0 && !flush(c)) c.closing = true, c.out.clear(), c.out_off = 0;
        }
        if (latest) sent_frame_id = latest->meta.frame_id;
        // Limits and closing (the clock again: the timestamps above may be newer than `now`).
        const std::uint64_t later = camera::boottime_ns();
        auto older_than = [later](std::uint64_t t, int ms) {
            return later > t && later - t > static_cast<std::uint64_t>(ms) * 1'000'000u;
        };
        for (auto it = clients.begin(); it != clients.end();) {
            Client& c = *it;
            bool drop = false;
            // Closing for a timeout: an ERROR after what is queued (whole
            // messages), nothing more, then the connection closes once that is
            // flushed or after 1 s more without progress.
            auto close_with = [&](const std::string& why) {
                proto::put_error(c.out, 0, proto::E_TIMEOUT, why);
                c.closing = true;
                c.subscribed = c.pending_get = false;
                c.last_progress_ns = later;
            };
            if (c.closing && c.pending() == 0) drop = true;
            else if (!c.closing && c.pending() > 0 && older_than(c.last_progress_ns, settings_.send_timeout_ms)) {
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
                drop = true; // a fatal error reply the peer does not read
            }
            if (drop) {
                ::close(c.fd);
                it = clients.erase(it);
            } else {
                ++it;
            }
        }
        health_.clients_connected = clients.size();
    }
    (void)sent_frame_id;
    for (Client& c : clients) ::close(c.fd);
    health_.clients_connected = 0;
}

} // namespace rfcam::daemon
