// SPDX-License-Identifier: MIT
// The listening TCP socket of the stream server and the HTTP server: one way
// to open it, one error text.
#pragma once

#include <arpa/inet.h>
#include <cerrno>
#include <cstdint>
#include <cstring>
#include <netinet/in.h>
#include <string>
#include <sys/socket.h>
#include <unistd.h>

namespace rfcam::daemon {

/// A non-blocking, close-on-exec socket listening on bind:port (port 0: any
/// free one). Returns the fd and sets bound_port, or returns -errno and sets
/// error ("WHAT: cannot listen on ADDR:PORT: reason").
inline int listen_tcp(const std::string& bind, int port, int backlog, const char* what, std::string& error,
                      int& bound_port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (fd < 0) {
        const int e = errno;
        error = std::string(what) + ": socket: " + std::strerror(e);
        return -e;
    }
    int one = 1;
    setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    inet_pton(AF_INET, bind.c_str(), &a.sin_addr);
    if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0 || ::listen(fd, backlog) < 0) {
        const int e = errno;
        error = std::string(what) + ": cannot listen on " + bind + ":" + std::to_string(port) + ": " + std::strerror(e);
        ::close(fd);
        return -e;
    }
    socklen_t len = sizeof a;
    getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
    bound_port = ntohs(a.sin_port);
    return fd;
}

} // namespace rfcam::daemon
