// SPDX-License-Identifier: MIT
// Logging with one category per module.
#include "log.hpp"

#include <array>
#include <cstdio>
#include <cstdlib>
#include <mutex>

namespace rfcam::daemon {

namespace {
constexpr std::array<std::string_view, static_cast<int>(LogCategory::Count)> kNames{
    "daemon", "config", "camera", "mcu", "gpio", "pairing", "pipeline", "server", "health", "console"};
std::array<std::atomic<int>, static_cast<int>(LogCategory::Count)> g_threshold{};
std::mutex g_write_mutex;
bool g_init = [] {
    for (auto& t : g_threshold) t = static_cast<int>(LogLevel::Info);
    return true;
}();
} // namespace

std::string_view category_name(LogCategory c) { return kNames[static_cast<std::size_t>(c)]; }

bool parse_log_level(std::string_view name, LogLevel& out) {
    static constexpr std::pair<std::string_view, LogLevel> levels[] = {
        {"debug", LogLevel::Debug}, {"info", LogLevel::Info}, {"warn", LogLevel::Warn},
        {"error", LogLevel::Error}, {"off", LogLevel::Off}};
    for (auto& [n, l] : levels)
        if (n == name) {
            out = l;
            return true;
        }
    return false;
}

bool parse_log_category(std::string_view name, LogCategory& out) {
    for (std::size_t i = 0; i < kNames.size(); ++i)
        if (kNames[i] == name) {
            out = static_cast<LogCategory>(i);
            return true;
        }
    return false;
}

void set_log_level(LogLevel level) {
    for (auto& t : g_threshold) t = static_cast<int>(level);
}
void set_log_level(LogCategory c, LogLevel level) { g_threshold[static_cast<std::size_t>(c)] = static_cast<int>(level); }
bool log_enabled(LogCategory c, LogLevel level) {
    (void)g_init;
    return static_cast<int>(level) >= g_threshold[static_cast<std::size_t>(c)].load(std::memory_order_relaxed);
}

LogLine::~LogLine() {
    static constexpr const char* lv[] = {"DEBUG", "INFO", "WARN", "ERROR", "OFF"};
    // journald adds the time; a syslog priority prefix lets it keep the level.
    static constexpr const char* prio[] = {"<7>", "<6>", "<4>", "<3>", "<3>"};
    const std::string msg = stream_.str();
    std::lock_guard lock(g_write_mutex);
    static const bool journal = std::getenv("JOURNAL_STREAM") != nullptr;
    std::fprintf(stderr, "%s%s %s: %s\n", journal ? prio[static_cast<int>(level_)] : "", lv[static_cast<int>(level_)],
                 kNames[static_cast<std::size_t>(category_)].data(), msg.c_str());
}

} // namespace rfcam::daemon
