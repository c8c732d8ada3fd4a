// SPDX-License-Identifier: MIT
// Test helper: the terminal end of a pty, what a technician's serial terminal is.
#pragma once

#include <algorithm>
#include <chrono>
#include <doctest/doctest.h>
#include <fcntl.h>
#include <poll.h>
#include <string>
#include <string_view>
#include <unistd.h>

namespace rfcam::test_support {

struct PtyTerminal {
    int fd = -1;
    std::string slave; // the path the console under test opens
    std::string seen;  // everything read so far
    int timeout_ms = 20000;

    explicit PtyTerminal(int wait_ms = 20000) : timeout_ms(wait_ms) {
        fd = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK);
        REQUIRE(fd >= 0);
        REQUIRE(::grantpt(fd) == 0);
        REQUIRE(::unlockpt(fd) == 0);
        slave = ::ptsname(fd);
    }
    ~PtyTerminal() { hang_up(); }
    PtyTerminal(const PtyTerminal&) = delete;
    PtyTerminal& operator=(const PtyTerminal&) = delete;

    void hang_up() {
        if (fd >= 0) ::close(fd);
        fd = -1;
    }
    void send(std::string_view bytes) {
        std::size_t done = 0;
        while (done < bytes.size()) {
            const ssize_t n = ::write(fd, bytes.data() + done, std::min<std::size_t>(bytes.size() - done, 256));
            if (n > 0) {
                done += static_cast<std::size_t>(n);
            } else {
                pollfd p{fd, POLLOUT, 0};
                ::poll(&p, 1, 50);
            }
        }
    }
    /// Reads until `what` has appeared after the read position `from`; returns the text from `from`.
    std::string until(const std::string& what, std::size_t from, int wait_ms = 0) {
        const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(wait_ms > 0 ? wait_ms : timeout_ms);
        while (seen.find(what, from) == std::string::npos && std::chrono::steady_clock::now() < end) {
            pollfd p{fd, POLLIN, 0};
            ::poll(&p, 1, 50);
            char buf[4096];
            const ssize_t n = ::read(fd, buf, sizeof buf);
            if (n > 0) seen.append(buf, static_cast<std::size_t>(n));
        }
        const auto at = seen.find(what, from);
        REQUIRE_MESSAGE(at != std::string::npos, "waiting for '" << what << "', got: " << seen.substr(from));
        return seen.substr(from, at + what.size() - from);
    }
    /// Sends a command line and returns its reply up to and including the next prompt.
    std::string command(std::string_view line, std::string_view eol = "\r\n") {
        const std::size_t from = seen.size();
        send(std::string(line) + std::string(eol));
        return until("rfcam> ", from);
    }
};

} // namespace rfcam::test_support
