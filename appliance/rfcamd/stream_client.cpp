// SPDX-License-Identifier: MIT
// A blocking client of the stream protocol.
#include "stream_client.hpp"

#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <netdb.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

namespace rfcam::proto {

StreamClient::~StreamClient() { close(); }

void StreamClient::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

std::string StreamClient::connect(const std::string& host, int port, int timeout_ms) {
    close();
    addrinfo hints{};
    hints.ai_family = AF_INET;
    hints.ai_socktype = SOCK_STREAM;
    addrinfo* res = nullptr;
    if (int r = getaddrinfo(host.c_str(), std::to_string(port).c_str(), &hints, &res); r != 0)
        return error_ = host + ": " + gai_strerror(r);
    fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    int rc = ::connect(fd_, res->ai_addr, res->ai_addrlen);
    freeaddrinfo(res);
    if (rc < 0 && errno == EINPROGRESS) {
        pollfd p{fd_, POLLOUT, 0};
        if (::poll(&p, 1, timeout_ms) == 1) {
            int err = 0;
            socklen_t len = sizeof err;
            getsockopt(fd_, SOL_SOCKET, SO_ERROR, &err, &len);
            rc = err ? -1 : 0;
            errno = err ? err : ETIMEDOUT;
        } else {
            errno = ETIMEDOUT;
        }
    }
    if (rc < 0) {
        error_ = "cannot connect to " + host + ":" + std::to_string(port) + ": " + std::strerror(errno);
        close();
        return error_;
    }
    int one = 1;
    setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    return {};
}

std::uint32_t StreamClient::send(std::uint16_t type, const std::vector<std::uint8_t>& payload) {
    if (fd_ < 0) {
        error_ = "not connected";
        return 0;
    }
    std::vector<std::uint8_t> m;
    Header h;
    h.type = type;
    h.request_id = next_id_++;
    h.payload_bytes = static_cast<std::uint32_t>(payload.size());
    put_header(m, h);
    m.insert(m.end(), payload.begin(), payload.end());
    std::size_t off = 0;
    while (off < m.size()) {
        const ssize_t n = ::send(fd_, m.data() + off, m.size() - off, MSG_NOSIGNAL);
        if (n < 0) {
            if (errno == EAGAIN || errno == EINTR) {
                pollfd p{fd_, POLLOUT, 0};
                ::poll(&p, 1, 1000);
                continue;
            }
            error_ = std::string("send: ") + std::strerror(errno);
            return 0;
        }
        off += static_cast<std::size_t>(n);
    }
    return h.request_id;
}

std::string StreamClient::read(Message& out, int timeout_ms) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    auto read_exact = [&](std::uint8_t* dst, std::size_t n) -> std::string {
        std::size_t got = 0;
        while (got < n) {
            const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now()).count();
            if (left <= 0) return "timed out after " + std::to_string(timeout_ms) + " ms";
            pollfd p{fd_, POLLIN, 0};
            if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
            const ssize_t r = ::recv(fd_, dst + got, n - got, 0);
            if (r == 0) return "connection closed by the server";
            if (r < 0) {
                if (errno == EAGAIN || errno == EINTR) continue;
                return std::string("recv: ") + std::strerror(errno);
            }
            got += static_cast<std::size_t>(r);
        }
        return {};
    };
    if (fd_ < 0) return error_ = "not connected";
    std::uint8_t h[kHeaderBytes];
    if (auto e = read_exact(h, sizeof h); !e.empty()) return error_ = e;
    out.header = get_header(h);
    if (out.header.magic != kMagic) return error_ = "bad magic from the server";
    if (out.header.payload_bytes > (256u << 20)) return error_ = "message too large";
    out.payload.resize(out.header.payload_bytes);
    if (auto e = read_exact(out.payload.data(), out.payload.size()); !e.empty()) return error_ = e;
    return {};
}

namespace {

/// An ERROR payload's code (u16 little endian), 0 when it is too short to hold one.
std::uint16_t error_code_of(const Message& m) {
    return m.payload.size() >= 2 ? static_cast<std::uint16_t>(m.payload[0] | (m.payload[1] << 8)) : 0;
}

} // namespace

std::string StreamClient::describe_error(const Message& m) {
    if (m.payload.size() < 4) return "error (no detail)";
    return std::string(error_name(error_code_of(m))) + ": " + std::string(m.payload.begin() + 4, m.payload.end());
}

std::string StreamClient::hello(const std::string& token, int timeout_ms) {
    std::vector<std::uint8_t> p{static_cast<std::uint8_t>(kVersion), 0, static_cast<std::uint8_t>(token.size() & 0xff),
                                static_cast<std::uint8_t>(token.size() >> 8)};
    p.insert(p.end(), token.begin(), token.end());
    if (!send(HELLO, p)) return error_;
    Message m;
    if (auto e = read(m, timeout_ms); !e.empty()) return e;
    if (m.header.type == ERROR) return error_ = describe_error(m);
    return {};
}

std::string StreamClient::request_json(std::uint16_t type, std::string& json, int timeout_ms, std::uint16_t* error_code) {
    if (error_code) *error_code = 0;
    const std::uint32_t id = send(type);
    if (!id) return error_;
    for (int i = 0; i < 64; ++i) {
        Message m;
        if (auto e = read(m, timeout_ms); !e.empty()) return e;
        if (m.header.request_id != id) continue;
        if (m.header.type == ERROR) {
            if (error_code) *error_code = error_code_of(m);
            return error_ = describe_error(m);
        }
        json.assign(m.payload.begin(), m.payload.end());
        return {};
    }
    return error_ = "no reply";
}

namespace {

// Every number stored under `key`, at any depth, in document order (an array
// under the key contributes its numbers).
void collect_numbers(const nlohmann::ordered_json& j, const std::string& key, std::vector<double>& out, bool first_only) {
    if (first_only && !out.empty()) return;
    if (j.is_object()) {
        for (const auto& [k, v] : j.items()) {
            if (k == key) {
                if (v.is_number()) out.push_back(v.get<double>());
                else if (v.is_array())
                    for (const auto& e : v)
                        if (e.is_number()) out.push_back(e.get<double>());
            }
            if (first_only && !out.empty()) return;
            collect_numbers(v, key, out, first_only);
        }
    } else if (j.is_array()) {
        for (const auto& e : j) collect_numbers(e, key, out, first_only);
    }
}

std::vector<double> numbers(const std::string& json, const std::string& key, bool first_only) {
    std::vector<double> v;
    const auto doc = nlohmann::ordered_json::parse(json, nullptr, false);
    if (!doc.is_discarded()) collect_numbers(doc, key, v, first_only);
    return v;
}

} // namespace

double json_number(const std::string& json, const std::string& key, double fallback) {
    const std::vector<double> v = numbers(json, key, true);
    return v.empty() ? fallback : v.front();
}

std::vector<double> json_numbers(const std::string& json, const std::string& key) { return numbers(json, key, false); }

} // namespace rfcam::proto
