// SPDX-License-Identifier: MIT
// One serial-console session: lines in, command replies out (each ending with a prompt), calibration on its own thread.
//
// Transport-agnostic: feed() takes raw bytes from wherever they came; every
// byte of output goes through the Output callback (called from the caller's
// thread for replies and from the calibration thread for its progress; never
// concurrently, never while holding a backend call). feed() never waits for
// the calibration, so `status` and `cancel` answer while it runs. Commands
// and replies: docs/console.md.
#pragma once

#include "calibration.hpp"
#include "console_backend.hpp"
#include "line_reader.hpp"

#include <atomic>
#include <cstdint>
#include <functional>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace rfcam::console {

class ConsoleSession {
public:
    using Output = std::function<void(std::string_view)>;
    struct Options {
        std::size_t max_line = 256;
        std::string prompt = "rfcam> ";
        bool echo = false; // echo typed bytes (a terminal without local echo)
    };
    struct Counters {
        std::uint64_t lines = 0, commands = 0, errors = 0, overlong = 0, non_printable_bytes = 0, noise_lines = 0;
        std::uint64_t calibrations = 0, calibrations_failed = 0;
    };

    ConsoleSession(ConsoleBackend& backend, Output output);
    ConsoleSession(ConsoleBackend& backend, Output output, Options options);
    ~ConsoleSession(); // cancels a running calibration and waits for it
    ConsoleSession(const ConsoleSession&) = delete;
    ConsoleSession& operator=(const ConsoleSession&) = delete;

    /// The banner and the first prompt.
    void greet();
    /// Raw bytes from the terminal.
    void feed(std::string_view bytes);
    /// Drops a partial line (the other end went away).
    void reset_input() { reader_.reset(); }

    [[nodiscard]] bool quit_requested() const { return quit_; }
    void clear_quit() { quit_ = false; }
    [[nodiscard]] bool calibrating() const { return running_.load(); }
    /// Waits for a running calibration to end (tests, shutdown).
    void wait_idle();
    [[nodiscard]] Counters counters() const;

private:
    void on_line(const LineReader::Line& line);
    void run_command(const std::vector<std::string>& words);
    void reply(const std::vector<std::string>& lines, bool error = false);
    void write(std::string_view text);
    void start_calibration(const std::vector<std::string>& words);
    void calibration_thread(calib::CalibrationRig* rig, calib::CalibrationOptions options, bool dry_run);
    void async_line(const std::string& line);
    std::vector<std::string> help(const std::string& topic) const;

    ConsoleBackend& backend_;
    Output output_;
    Options options_;
    LineReader reader_;
    mutable std::mutex out_mutex_;   // one writer at a time: replies and progress never interleave mid-line
    mutable std::mutex state_mutex_; // counters, last calibration summary
    Counters counters_;
    bool quit_ = false;
    std::thread job_;
    std::atomic<bool> running_{false};
    std::atomic<bool> cancel_{false};
    std::string job_step_;     // last progress line
    std::string last_result_;  // one line about the last calibration
};

} // namespace rfcam::console
