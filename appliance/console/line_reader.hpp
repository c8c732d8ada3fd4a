// SPDX-License-Identifier: MIT
// Splits a raw byte stream into command lines: CR, LF or CRLF, a length limit, non-printable bytes flagged.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>

namespace rfcam::console {

class LineReader {
public:
    /// What ended a line, and what was wrong with it.
    struct Line {
        std::string text;        // printable ASCII only (0x20..0x7e)
        bool overlong = false;   // longer than the limit: text is empty, the line was discarded
        int non_printable = 0;   // control or non-ASCII bytes seen in it (dropped from text)
        bool interrupted = false; // Ctrl-C ended it (text discarded)
    };
    using Sink = std::function<void(const Line&)>;
    /// Echo of what the user typed (printable bytes, backspace erasing, line ends).
    using Echo = std::function<void(std::string_view)>;

    explicit LineReader(std::size_t max_line = 256) : max_line_(max_line) {}

    /// Feeds bytes; calls `sink` for every completed line. CR, LF and CRLF
    /// each end one line (LF right after CR is the same line end). Backspace
    /// and DEL erase one byte. Never allocates beyond max_line per line.
    void feed(std::string_view bytes, const Sink& sink, const Echo& echo = nullptr);
    /// Drops a partial line (e.g. after a disconnect).
    void reset();
    [[nodiscard]] std::size_t pending() const { return text_.size(); }

private:
    std::size_t max_line_;
    std::string text_;
    bool overlong_ = false;
    int non_printable_ = 0;
    bool after_cr_ = false;
};

} // namespace rfcam::console
