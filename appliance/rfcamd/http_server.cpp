// SPDX-License-Identifier: MIT
// The HTTP server: libmicrohttpd on one polling thread, live frames and snapshots encoded on one encoder thread.
#include "http_server.hpp"

#include "http_render.hpp"
#include "listen_socket.hpp"
#include "log.hpp"
#include "rfcam/camera/clock.hpp"

#include <pthread.h>
#include <microhttpd.h>

#include <algorithm>
#include <arpa/inet.h>
#include <cerrno>
#include <cstdarg>
#include <cstdio>
#include <cstring>
#include <fcntl.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <poll.h>
#include <sys/resource.h>
#include <string_view>
#include <sys/eventfd.h>
#include <unistd.h>

namespace rfcam::daemon {

namespace {

constexpr const char* kBoundary = "rfcamframe";
constexpr std::size_t kStreamBlock = 64 * 1024;
constexpr int kHttpNice = 10; // the HTTP threads' nice value (above the daemon's other threads)
constexpr std::size_t kMaxDroppedBody = 64 * 1024; // a request body beyond this: closed without a reply

/// Whether `line` (the first request line, without CRLF) looks like an HTTP
/// request line: METHOD SP target SP HTTP/d.d, printable ASCII.
bool plausible_request_line(std::string_view line) {
    const std::size_t sp1 = line.find(' ');
    if (sp1 == std::string_view::npos || sp1 == 0 || sp1 > 16) return false;
    for (std::size_t i = 0; i < sp1; ++i)
        if (line[i] < 'A' || line[i] > 'Z') return false;
    const std::size_t sp2 = line.find(' ', sp1 + 1);
    if (sp2 == std::string_view::npos || sp2 == sp1 + 1) return false;
    for (std::size_t i = sp1 + 1; i < sp2; ++i)
        if (line[i] <= 0x20 || line[i] >= 0x7f) return false;
    const std::string_view version = line.substr(sp2 + 1);
    return version.size() == 8 && version.substr(0, 5) == "HTTP/" && version[5] >= '0' && version[5] <= '9' &&
           version[6] == '.' && version[7] >= '0' && version[7] <= '9';
}

/// Answers `code` on a connection the gate refuses, and closes it.
void refuse(int fd, int code, const char* reason, const char* message) {
    char b[512];
    const int body = static_cast<int>(std::strlen(message)) + 5;
    const int n = std::snprintf(b, sizeof b,
                                "HTTP/1.1 %d %s\r\nConnection: close\r\nContent-Type: text/plain; charset=utf-8\r\n"
                                "Content-Length: %d\r\n\r\n%d %s\n",
                                code, reason, body, code, message);
    if (n > 0) [[maybe_unused]] auto w = ::send(fd, b, static_cast<std::size_t>(std::min(n, static_cast<int>(sizeof b) - 1)), MSG_NOSIGNAL);
    ::shutdown(fd, SHUT_WR);
    ::close(fd);
}

/// Lowers the calling thread's scheduling priority (Linux: nice is per thread), once per
/// thread: the HTTP threads yield the CPU to capture, extraction and the TCP server.
void yield_to_the_stream() {
    thread_local bool done = false;
    if (done) return;
    done = true;
    [[maybe_unused]] const int r = setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), kHttpNice);
}

bool same_token(const char* given, const std::string& token) {
    // Every byte compared whatever the first difference (no early exit on the secret).
    const std::size_t n = std::strlen(given);
    unsigned diff = n == token.size() ? 0u : 1u;
    for (std::size_t i = 0; i < token.size(); ++i)
        diff |= static_cast<unsigned>(static_cast<unsigned char>(token[i]) ^ static_cast<unsigned char>(i < n ? given[i] : 0));
    return diff == 0;
}

} // namespace

struct HttpServer::Part {
    std::uint64_t frame_id = 0;
    std::vector<std::uint8_t> bytes; // boundary, part headers, JPEG, CRLF
};

struct HttpServer::Stream {
    HttpServer* server = nullptr;
    MHD_Connection* connection = nullptr;
    std::shared_ptr<const Part> part; // being sent
    std::size_t off = 0;
    std::uint64_t last_id = 0;
    bool suspended = false; // under the server's mutex
};

struct HttpServer::Snapshot {
    MHD_Connection* connection = nullptr;
    unsigned layers = 0;
    std::shared_ptr<EdgeFrame> frame;
    std::uint64_t frame_id = 0;
    bool suspended = false; // under the server's mutex
    bool done = false;
    std::string error;
    std::vector<std::uint8_t> png;
};

struct HttpServer::Request {
    std::shared_ptr<Snapshot> snapshot; // a suspended /snapshot.png
    std::size_t body_bytes = 0;         // request body bytes dropped
};

// libmicrohttpd's callbacks (C linkage types, static members' access).
struct HttpCallbacks {
    static MHD_Result respond(HttpServer& s, MHD_Connection* c, unsigned code, const char* type, const std::string& body,
                              bool close, const char* extra_name = nullptr, const char* extra_value = nullptr) {
        MHD_Response* r = MHD_create_response_from_buffer(body.size(), const_cast<char*>(body.data()), MHD_RESPMEM_MUST_COPY);
        if (!r) return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type);
        MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
        MHD_add_response_header(r, "X-Content-Type-Options", "nosniff");
        if (extra_name) MHD_add_response_header(r, extra_name, extra_value);
        if (close) MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
        const MHD_Result q = MHD_queue_response(c, code, r);
        MHD_destroy_response(r);
        s.metrics_.count_response(static_cast<int>(code));
        return q;
    }
    static MHD_Result fail(HttpServer& s, MHD_Connection* c, unsigned code, const std::string& message,
                           const char* extra_name = nullptr, const char* extra_value = nullptr) {
        return respond(s, c, code, "text/plain; charset=utf-8", std::to_string(code) + " " + message + "\n", true,
                       extra_name, extra_value);
    }

    static MHD_Result count_header(void* cls, MHD_ValueKind, const char* key, const char* value) {
        auto* total = static_cast<std::size_t*>(cls);
        *total += std::strlen(key) + (value ? std::strlen(value) : 0) + 4; // "key: value\r\n"
        return MHD_YES;
    }

    static bool authorized(HttpServer& s, MHD_Connection* c) {
        const std::string& token = s.settings_.token;
        if (token.empty()) return true;
        if (const char* a = MHD_lookup_connection_value(c, MHD_HEADER_KIND, MHD_HTTP_HEADER_AUTHORIZATION);
            a && std::strncmp(a, "Bearer ", 7) == 0)
            return same_token(a + 7, token);
        char* password = nullptr;
        char* user = MHD_basic_auth_get_username_password(c, &password);
        const bool ok = password && same_token(password, token);
        if (user) MHD_free(user);
        if (password) MHD_free(password);
        return ok;
    }

    static MHD_Result on_request(void* cls, MHD_Connection* c, const char* url, const char* method, const char*,
                                 const char*, size_t* upload_size, void** con_cls) {
        HttpServer& s = *static_cast<HttpServer*>(cls);
        auto* req = static_cast<HttpServer::Request*>(*con_cls);
        if (!req) { // the headers are in: the reply comes with the next call (the library keeps the connection then)
            req = new HttpServer::Request;
            *con_cls = req;
            return MHD_YES;
        }
        if (req->snapshot) {
            return snapshot_resumed(s, c, *req);
        }
        // A body is read and dropped (the reply can only be queued once it is in),
        // up to a bound; a request with more is closed without a reply.
        if (*upload_size != 0) {
            req->body_bytes += *upload_size;
            *upload_size = 0;
            return req->body_bytes > kMaxDroppedBody ? MHD_NO : MHD_YES;
        }
        const bool get = std::strcmp(method, MHD_HTTP_METHOD_GET) == 0 || std::strcmp(method, MHD_HTTP_METHOD_HEAD) == 0;
        if (!get) return fail(s, c, MHD_HTTP_METHOD_NOT_ALLOWED, "method not allowed (GET or HEAD)", MHD_HTTP_HEADER_ALLOW, "GET, HEAD");
        if (req->body_bytes != 0) return fail(s, c, MHD_HTTP_BAD_REQUEST, "a GET carries no body");
        std::size_t header_bytes = std::strlen(url) + std::strlen(method) + 12;
        MHD_get_connection_values(c, MHD_HEADER_KIND, &count_header, &header_bytes);
        MHD_get_connection_values(c, MHD_GET_ARGUMENT_KIND, &count_header, &header_bytes);
        if (header_bytes > s.settings_.max_header_bytes)
            return fail(s, c, MHD_HTTP_REQUEST_HEADER_FIELDS_TOO_LARGE,
                        "request header fields too large (http.max_header_bytes " + std::to_string(s.settings_.max_header_bytes) + ")");
        if (!authorized(s, c)) {
            const std::string body = "401 unauthorized: send \"Authorization: Bearer TOKEN\" or the token as Basic password\n";
            MHD_Response* r = MHD_create_response_from_buffer(body.size(), const_cast<char*>(body.data()), MHD_RESPMEM_MUST_COPY);
            if (!r) return MHD_NO;
            MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "text/plain; charset=utf-8");
            MHD_add_response_header(r, MHD_HTTP_HEADER_CONNECTION, "close");
            const MHD_Result q = MHD_queue_basic_auth_fail_response(c, "rfcam", r);
            MHD_destroy_response(r);
            s.metrics_.count_response(401);
            return q;
        }
        const std::string path = url;
        if (path == "/" || path == "/index.html")
            return respond(s, c, MHD_HTTP_OK, "text/html; charset=utf-8", live_view_page(), false);
        if (path == "/status") return respond(s, c, MHD_HTTP_OK, "application/json", s.hooks_.status() + "\n", false);
        if (path == "/info") return respond(s, c, MHD_HTTP_OK, "application/json", s.hooks_.info() + "\n", false);
        if (path == "/metrics")
            return respond(s, c, MHD_HTTP_OK, "text/plain; version=0.0.4; charset=utf-8",
                           render_metrics(s.health_, s.metrics_, s.hooks_.gauges ? s.hooks_.gauges() : DaemonGauges{}), false);
        if (path == "/stream") return stream(s, c);
        if (path == "/snapshot.png") return snapshot(s, c, *req);
        std::string shown;
        for (char ch : path.substr(0, 200)) shown += (ch >= 0x20 && ch < 0x7f) ? ch : '?';
        return fail(s, c, MHD_HTTP_NOT_FOUND, "not found: " + shown + " (/, /stream, /snapshot.png, /status, /info, /metrics)");
    }

    static MHD_Result stream(HttpServer& s, MHD_Connection* c) {
        auto* st = new HttpServer::Stream;
        st->server = &s;
        st->connection = c;
        {
            std::lock_guard lock(s.mutex_);
            if (s.stopping_) {
                delete st;
                return fail(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "stopping");
            }
            s.streams_.push_back(st);
            ++s.metrics_.viewers;
        }
        s.cv_.notify_all(); // the newest frame may not be encoded yet: nobody was watching
        MHD_Response* r = MHD_create_response_from_callback(MHD_SIZE_UNKNOWN, kStreamBlock, &stream_read, st, &stream_free);
        if (!r) {
            stream_free(st);
            return MHD_NO;
        }
        const std::string type = std::string("multipart/x-mixed-replace; boundary=") + kBoundary;
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, type.c_str());
        MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
        const MHD_Result q = MHD_queue_response(c, MHD_HTTP_OK, r);
        MHD_destroy_response(r);
        s.metrics_.count_response(200);
        return q;
    }

    static ssize_t stream_read(void* cls, uint64_t, char* buf, size_t max) {
        auto* st = static_cast<HttpServer::Stream*>(cls);
        HttpServer& s = *st->server;
        if (!st->part || st->off >= st->part->bytes.size()) {
            std::lock_guard lock(s.mutex_);
            if (s.stopping_) return MHD_CONTENT_READER_END_OF_STREAM;
            if (!s.part_ || s.part_->frame_id <= st->last_id) {
                // Nothing newer yet: out of the poll set until the encoder has one.
                st->part.reset();
                st->suspended = true;
                MHD_suspend_connection(st->connection);
                return 0;
            }
            if (st->last_id && s.part_->frame_id > st->last_id + 1)
                s.metrics_.live_frames_skipped += s.part_->frame_id - st->last_id - 1;
            st->part = s.part_;
            st->off = 0;
            st->last_id = st->part->frame_id;
            ++s.metrics_.live_frames_sent;
        }
        const std::size_t n = std::min(max, st->part->bytes.size() - st->off);
        std::memcpy(buf, st->part->bytes.data() + st->off, n);
        st->off += n;
        return static_cast<ssize_t>(n);
    }

    static void stream_free(void* cls) {
        auto* st = static_cast<HttpServer::Stream*>(cls);
        HttpServer& s = *st->server;
        {
            std::lock_guard lock(s.mutex_);
            auto it = std::find(s.streams_.begin(), s.streams_.end(), st);
            if (it != s.streams_.end()) {
                s.streams_.erase(it);
                --s.metrics_.viewers;
            }
        }
        delete st;
    }

    static MHD_Result snapshot(HttpServer& s, MHD_Connection* c, HttpServer::Request& req) {
        unsigned layers = kDefaultLayers;
        if (const char* l = MHD_lookup_connection_value(c, MHD_GET_ARGUMENT_KIND, "layers"))
            if (auto e = parse_layers(l, layers); !e.empty()) return fail(s, c, MHD_HTTP_BAD_REQUEST, "layers: " + e);
        std::shared_ptr<HttpServer::Snapshot> cached;
        {
            std::lock_guard lock(s.mutex_);
            if (s.stopping_) return fail(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "stopping");
            if (!s.latest_)
                return fail(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "no edge frame published yet", MHD_HTTP_HEADER_RETRY_AFTER, "1");
            if ((layers & LAYER_CONFIDENCE) && s.latest_->confidence.width() == 0)
                return fail(s, c, MHD_HTTP_NOT_FOUND, "no confidence layer: pipeline.confidence is false");
            if (s.snapshot_cache_ && s.snapshot_cache_->frame_id == s.latest_->meta.frame_id &&
                s.snapshot_cache_->layers == layers) {
                cached = s.snapshot_cache_;
            } else {
                auto job = std::make_shared<HttpServer::Snapshot>();
                job->connection = c;
                job->layers = layers;
                job->frame = s.latest_;
                job->frame_id = s.latest_->meta.frame_id;
                job->suspended = true;
                s.snapshot_jobs_.push_back(job);
                s.snapshot_waiting_.push_back(job);
                req.snapshot = job;
                MHD_suspend_connection(c); // resumed by the encoder thread (or stop())
            }
        }
        if (cached) return png(s, c, *cached);
        s.cv_.notify_all();
        return MHD_YES;
    }

    static MHD_Result snapshot_resumed(HttpServer& s, MHD_Connection* c, HttpServer::Request& req) {
        const std::shared_ptr<HttpServer::Snapshot> job = std::move(req.snapshot);
        {
            std::lock_guard lock(s.mutex_);
            if (!job->done) return fail(s, c, MHD_HTTP_SERVICE_UNAVAILABLE, "stopping");
        }
        if (!job->error.empty()) return fail(s, c, MHD_HTTP_INTERNAL_SERVER_ERROR, job->error);
        return png(s, c, *job);
    }

    static MHD_Result png(HttpServer& s, MHD_Connection* c, const HttpServer::Snapshot& job) {
        MHD_Response* r = MHD_create_response_from_buffer(job.png.size(), const_cast<std::uint8_t*>(job.png.data()),
                                                          MHD_RESPMEM_MUST_COPY);
        if (!r) return MHD_NO;
        MHD_add_response_header(r, MHD_HTTP_HEADER_CONTENT_TYPE, "image/png");
        MHD_add_response_header(r, MHD_HTTP_HEADER_CACHE_CONTROL, "no-store");
        const std::string id = std::to_string(job.frame_id);
        MHD_add_response_header(r, "X-Frame-Id", id.c_str());
        const MHD_Result q = MHD_queue_response(c, MHD_HTTP_OK, r);
        MHD_destroy_response(r);
        s.metrics_.count_response(200);
        return q;
    }

    static void on_completed(void*, MHD_Connection*, void** con_cls, MHD_RequestTerminationCode) {
        delete static_cast<HttpServer::Request*>(*con_cls);
        *con_cls = nullptr;
    }

    static void on_connection(void* cls, MHD_Connection*, void**, MHD_ConnectionNotificationCode code) {
        yield_to_the_stream(); // on libmicrohttpd's polling thread
        HttpServer& s = *static_cast<HttpServer*>(cls);
        if (code == MHD_CONNECTION_NOTIFY_STARTED) {
            ++s.metrics_.connections;
            ++s.metrics_.connections_total;
        } else if (code == MHD_CONNECTION_NOTIFY_CLOSED) {
            --s.metrics_.connections;
        }
    }

    static void on_log(void*, const char* fmt, va_list ap) {
        char b[512];
        std::vsnprintf(b, sizeof b, fmt, ap);
        std::string line = b;
        while (!line.empty() && (line.back() == '\n' || line.back() == '\r')) line.pop_back();
        RFCAM_LOG(Server, Debug) << "http: " << line;
    }
};

HttpServer::HttpServer(const HttpSettings& settings, const Rig& rig, Health& health, Hooks hooks)
    : settings_(settings), rig_(rig), health_(health), hooks_(std::move(hooks)) {}

HttpServer::~HttpServer() { stop(); }

int HttpServer::start() {
    int bound = 0;
    const int fd = listen_tcp(settings_.bind, settings_.port, 64, "http", error_, bound);
    if (fd < 0) return fd;
    listen_fd_ = fd;
    port_ = bound;
    {
        std::lock_guard lock(mutex_);
        stopping_ = false;
    }
    // The connection's memory pool holds the request line and headers and the
    // write buffer: headers well over the limit are refused by the library
    // itself (431), the rest by the handler's exact count.
    const std::size_t pool = 2 * static_cast<std::size_t>(settings_.max_header_bytes) + 32 * 1024;
    mhd_ = MHD_start_daemon(MHD_USE_AUTO_INTERNAL_THREAD | MHD_ALLOW_SUSPEND_RESUME | MHD_USE_ERROR_LOG |
                                MHD_USE_NO_LISTEN_SOCKET,
                            0, nullptr, nullptr, &HttpCallbacks::on_request, this,
                            MHD_OPTION_CONNECTION_LIMIT, static_cast<unsigned>(settings_.max_connections),
                            MHD_OPTION_CONNECTION_TIMEOUT, static_cast<unsigned>(settings_.timeout_s),
                            MHD_OPTION_CONNECTION_MEMORY_LIMIT, pool,
                            MHD_OPTION_NOTIFY_COMPLETED, &HttpCallbacks::on_completed, this,
                            MHD_OPTION_NOTIFY_CONNECTION, &HttpCallbacks::on_connection, this,
                            MHD_OPTION_EXTERNAL_LOGGER, &HttpCallbacks::on_log, this,
                            MHD_OPTION_STRICT_FOR_CLIENT, 1,
                            MHD_OPTION_END);
    if (!mhd_) {
        error_ = "http: libmicrohttpd did not start on " + settings_.bind + ":" + std::to_string(port_);
        ::close(listen_fd_);
        listen_fd_ = -1;
        return -EIO;
    }
    gate_wake_fd_ = eventfd(0, EFD_NONBLOCK | EFD_CLOEXEC);
    gate_stop_ = false;
    gate_ = std::thread([this] { gate_loop(); });
    encoder_ = std::thread([this] { encoder_loop(); });
    RFCAM_LOG(Server, Info) << "http: live view on http://" << settings_.bind << ":" << port_ << "/";
    return 0;
}

void HttpServer::gate_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-httpgate"); // for top -H, perf and gdb
    yield_to_the_stream();
    struct Pending {
        int fd;
        std::uint64_t since_ns;
        sockaddr_in addr;
    };
    std::vector<Pending> pending;
    std::vector<pollfd> fds;
    std::vector<char> peek(settings_.max_header_bytes + 1);
    const std::uint64_t timeout_ns = static_cast<std::uint64_t>(settings_.timeout_s) * 1'000'000'000u;
    while (!gate_stop_) {
        fds.clear();
        fds.push_back({gate_wake_fd_, POLLIN, 0});
        // Accept only while the gate holds fewer than the connection limit
        // (the rest wait in the listen backlog); libmicrohttpd applies the
        // limit to the connections it serves.
        const bool accepting = pending.size() < static_cast<std::size_t>(settings_.max_connections);
        fds.push_back({accepting ? listen_fd_ : -1, POLLIN, 0});
        for (const Pending& p : pending) fds.push_back({p.fd, POLLIN, 0});
        ::poll(fds.data(), fds.size(), 250);
        if (gate_stop_) break;
        const std::uint64_t now = camera::boottime_ns();
        if (fds[1].revents & POLLIN)
            for (int i = 0; i < 16; ++i) {
                Pending p{};
                socklen_t len = sizeof p.addr;
                p.fd = ::accept4(listen_fd_, reinterpret_cast<sockaddr*>(&p.addr), &len, SOCK_NONBLOCK | SOCK_CLOEXEC);
                if (p.fd < 0) break;
                p.since_ns = now;
                pending.push_back(p);
            }
        for (std::size_t i = 0; i < pending.size();) {
            Pending& p = pending[i];
            const ssize_t n = ::recv(p.fd, peek.data(), peek.size(), MSG_PEEK);
            bool done = false;
            if (n == 0 || (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK)) {
                ::close(p.fd); // gone before its request
                done = true;
            } else if (n > 0) {
                const std::string_view got(peek.data(), static_cast<std::size_t>(n));
                const std::size_t eol = got.find('\n');
                if (eol != std::string_view::npos) {
                    std::string_view line = got.substr(0, eol);
                    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
                    if (plausible_request_line(line) &&
                        metrics_.connections.load() >= static_cast<std::uint64_t>(settings_.max_connections)) {
                        refuse(p.fd, 503, "Service Unavailable", "busy: http.max_connections connections are open");
                        metrics_.count_response(503);
                    } else if (plausible_request_line(line)) {
                        if (MHD_add_connection(mhd_, p.fd, reinterpret_cast<const sockaddr*>(&p.addr), sizeof p.addr) != MHD_YES) {
                            RFCAM_LOG(Server, Debug) << "http: connection refused (http.max_connections)";
                        }
                    } else {
                        refuse(p.fd, 400, "Bad Request", "bad request: not an HTTP/1.x request line");
                        metrics_.count_response(400);
                    }
                    done = true;
                } else if (static_cast<std::size_t>(n) > settings_.max_header_bytes) {
                    refuse(p.fd, 431, "Request Header Fields Too Large", "request line too long (http.max_header_bytes)");
                    metrics_.count_response(431);
                    done = true;
                }
            }
            if (!done && now - p.since_ns > timeout_ns) {
                refuse(p.fd, 408, "Request Timeout", "no request line in time (http.timeout_s)");
                metrics_.count_response(0);
                done = true;
            }
            if (done) {
                pending[i] = pending.back();
                pending.pop_back();
            } else {
                ++i;
            }
        }
    }
    for (const Pending& p : pending) ::close(p.fd);
}

void HttpServer::resume_all_locked() {
    for (Stream* st : streams_)
        if (st->suspended) {
            st->suspended = false;
            MHD_resume_connection(st->connection);
        }
}

void HttpServer::stop() {
    if (!mhd_) return;
    {
        std::lock_guard lock(mutex_);
        stopping_ = true;
        resume_all_locked();
        for (auto& job : snapshot_waiting_)
            if (job->suspended) {
                job->suspended = false;
                MHD_resume_connection(job->connection);
            }
        snapshot_waiting_.clear();
        snapshot_jobs_.clear();
    }
    cv_.notify_all();
    if (encoder_.joinable()) encoder_.join();
    gate_stop_ = true;
    std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(gate_wake_fd_, &one, sizeof one);
    if (gate_.joinable()) gate_.join();
    MHD_stop_daemon(mhd_); // closes every connection it was handed
    mhd_ = nullptr;
    ::close(listen_fd_);
    ::close(gate_wake_fd_);
    listen_fd_ = gate_wake_fd_ = -1;
    std::lock_guard lock(mutex_);
    latest_.reset();
    part_.reset();
    snapshot_cache_.reset();
}

void HttpServer::publish(const std::shared_ptr<EdgeFrame>& frame) {
    const proto::FrameMeta& m = frame->meta;
    metrics_.extraction.observe(static_cast<double>(m.extraction_us) / 1e6);
    const std::uint64_t exposed = std::max(m.m1_timestamp_ns, m.m2_timestamp_ns);
    if (m.published_ns > exposed && exposed) metrics_.latency.observe(static_cast<double>(m.published_ns - exposed) / 1e9);
    bool wake = false;
    {
        std::lock_guard lock(mutex_);
        latest_ = frame;
        wake = !streams_.empty();
    }
    if (wake) cv_.notify_all();
}

void HttpServer::encoder_loop() {
    pthread_setname_np(pthread_self(), "rfcamd-httpenc"); // for top -H, perf and gdb
    yield_to_the_stream();
    for (;;) {
        std::shared_ptr<Snapshot> job;
        std::shared_ptr<EdgeFrame> live;
        {
            std::unique_lock lock(mutex_);
            cv_.wait(lock, [&] {
                return stopping_ || !snapshot_jobs_.empty() ||
                       (latest_ && latest_->meta.frame_id > live_done_id_ && !streams_.empty());
            });
            if (stopping_) return;
            if (!snapshot_jobs_.empty()) {
                job = std::move(snapshot_jobs_.front());
                snapshot_jobs_.pop_front();
            } else {
                live = latest_;
                live_done_id_ = live->meta.frame_id;
            }
        }
        if (job) {
            encode_snapshot(*job);
            std::lock_guard lock(mutex_);
            job->done = true;
            job->frame.reset();
            snapshot_cache_ = job;
            auto it = std::find(snapshot_waiting_.begin(), snapshot_waiting_.end(), job);
            if (it != snapshot_waiting_.end()) snapshot_waiting_.erase(it);
            if (job->suspended && !stopping_) {
                job->suspended = false;
                MHD_resume_connection(job->connection);
            }
            continue;
        }
        encode_live(live);
    }
}

void HttpServer::encode_live(const std::shared_ptr<EdgeFrame>& f) {
    const std::uint64_t t0 = camera::boottime_ns();
    const ColorImage image = render_layers(*f, rig_, kDefaultLayers, true);
    std::vector<std::uint8_t> jpeg;
    if (auto e = jpeg_encode(image, settings_.jpeg_quality, jpeg); !e.empty()) {
        RFCAM_LOG(Server, Warn) << "http: live frame " << f->meta.frame_id << ": " << e;
        return;
    }
    const proto::FrameMeta& m = f->meta;
    const std::uint64_t exposed = std::max(m.m1_timestamp_ns, m.m2_timestamp_ns);
    char head[512];
    const int n = std::snprintf(head, sizeof head,
                                "--%s\r\nContent-Type: image/jpeg\r\nContent-Length: %zu\r\nX-Frame-Id: %llu\r\n"
                                "X-Extraction-Ms: %.3f\r\nX-Latency-Ms: %.3f\r\nX-Dropped-Frames: %llu\r\n\r\n",
                                kBoundary, jpeg.size(), static_cast<unsigned long long>(m.frame_id),
                                static_cast<double>(m.extraction_us) / 1000.0,
                                m.published_ns > exposed && exposed ? static_cast<double>(m.published_ns - exposed) / 1e6 : 0.0,
                                static_cast<unsigned long long>(m.dropped_frames));
    auto part = std::make_shared<Part>();
    part->frame_id = m.frame_id;
    part->bytes.reserve(static_cast<std::size_t>(n) + jpeg.size() + 2);
    part->bytes.insert(part->bytes.end(), head, head + n);
    part->bytes.insert(part->bytes.end(), jpeg.begin(), jpeg.end());
    part->bytes.push_back('\r');
    part->bytes.push_back('\n');
    metrics_.live_encode.observe(static_cast<double>(camera::boottime_ns() - t0) / 1e9);
    ++metrics_.live_frames_encoded;
    std::lock_guard lock(mutex_);
    part_ = std::move(part);
    if (!stopping_) resume_all_locked();
}

void HttpServer::encode_snapshot(Snapshot& s) {
    const ColorImage image = render_layers(*s.frame, rig_, s.layers, false);
    if (auto e = proto::png_encode_rgb(image, s.png); !e.empty()) s.error = "snapshot: " + e;
    ++metrics_.snapshots_encoded;
}

} // namespace rfcam::daemon
