// SPDX-License-Identifier: MIT
// The console on a tty (UART, USB gadget serial, a pty in tests): termios, poll(), reconnect after hangup.
//
// One thread owns the port: poll() on the tty and a wake-up pipe, reads go to
// the ConsoleSession, output is queued (bounded: a terminal that stops
// reading loses output, counted, and never blocks anyone) and written when
// the port accepts it. When the other end hangs up (pty closed, USB cable
// out) the port is closed and reopened every reopen_ms until it is back.
#pragma once

#include "console_session.hpp"

#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace rfcam::console {

class SerialConsole {
public:
    struct Options {
        std::string path;          // e.g. /dev/ttyGS0, /dev/ttyAMA0, a pty's slave
        int baud = 115200;         // ignored by ptys
        int reopen_ms = 200;
        std::size_t max_queued_output = 64 * 1024;
        ConsoleSession::Options session;
    };
    struct Counters {
        std::uint64_t bytes_in = 0, bytes_out = 0, output_dropped = 0, hangups = 0, reopens = 0;
    };

    SerialConsole(ConsoleBackend& backend, Options options);
    ~SerialConsole();
    SerialConsole(const SerialConsole&) = delete;
    SerialConsole& operator=(const SerialConsole&) = delete;

    /// Opens the port (a clear error when it does not exist or is no tty)
    /// and starts the console thread. Returns empty on success.
    std::string start();
    /// Stops the thread (a running calibration is cancelled) and closes the port.
    void stop();

    [[nodiscard]] bool connected() const { return fd_.load() >= 0; }
    [[nodiscard]] Counters counters() const;
    [[nodiscard]] std::string last_error() const;
    ConsoleSession& session() { return *session_; }

private:
    std::string open_port();
    void close_port();
    void loop();
    void enqueue(std::string_view text);
    void wake();

    ConsoleBackend& backend_;
    Options options_;
    std::unique_ptr<ConsoleSession> session_;
    std::atomic<int> fd_{-1};
    int wake_[2] = {-1, -1};
    std::thread thread_;
    std::atomic<bool> stop_{false};
    mutable std::mutex mutex_; // output queue, counters, last error
    std::string queue_;
    Counters counters_;
    std::string last_error_;
};

} // namespace rfcam::console
