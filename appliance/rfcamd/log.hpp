// SPDX-License-Identifier: MIT
// Logging with one category per module: "LEVEL category: message" lines on stderr (journald keeps them).
//
//   RFCAM_LOG(Pairing, Warn) << "frame " << seq << " dropped: " << reason;
// A line is written only when its level passes the category's threshold.
#pragma once

#include <atomic>
#include <sstream>
#include <string>
#include <string_view>

namespace rfcam::daemon {

enum class LogLevel : int { Debug = 0, Info = 1, Warn = 2, Error = 3, Off = 4 };

enum class LogCategory : int { Daemon, Config, Camera, Mcu, Gpio, Pairing, Pipeline, Server, Health, Console, Count };

std::string_view category_name(LogCategory c);
bool parse_log_level(std::string_view name, LogLevel& out);
bool parse_log_category(std::string_view name, LogCategory& out);

/// Thresholds, set once at start (from [log]) and read by every thread.
void set_log_level(LogLevel level);
void set_log_level(LogCategory c, LogLevel level);
bool log_enabled(LogCategory c, LogLevel level);

class LogLine {
public:
    LogLine(LogCategory c, LogLevel l) : category_(c), level_(l) {}
    ~LogLine();
    LogLine(const LogLine&) = delete;
    LogLine& operator=(const LogLine&) = delete;
    template <class T> LogLine& operator<<(const T& v) {
        stream_ << v;
        return *this;
    }

private:
    LogCategory category_;
    LogLevel level_;
    std::ostringstream stream_;
};

} // namespace rfcam::daemon

#define RFCAM_LOG(cat, lvl)                                                                                  \
    if (!::rfcam::daemon::log_enabled(::rfcam::daemon::LogCategory::cat, ::rfcam::daemon::LogLevel::lvl)) \
        ;                                                                                                    \
    else                                                                                                     \
        ::rfcam::daemon::LogLine(::rfcam::daemon::LogCategory::cat, ::rfcam::daemon::LogLevel::lvl)
