// SPDX-License-Identifier: MIT
// Splits a raw byte stream into command lines: CR, LF or CRLF, a length limit, non-printable bytes flagged.
#include "line_reader.hpp"

namespace rfcam::console {

void LineReader::reset() {
    text_.clear();
    overlong_ = false;
    non_printable_ = 0;
    after_cr_ = false;
}

void LineReader::feed(std::string_view bytes, const Sink& sink, const Echo& echo) {
    for (const char ch : bytes) {
        const auto c = static_cast<unsigned char>(ch);
        if (c == '\n' && after_cr_) { // the LF of a CRLF
            after_cr_ = false;
            continue;
        }
        after_cr_ = c == '\r';
        if (c == '\r' || c == '\n') {
            Line l;
            l.overlong = overlong_;
            l.non_printable = non_printable_;
            if (!overlong_) l.text = std::move(text_);
            reset();
            after_cr_ = c == '\r';
            if (echo) echo("\r\n");
            sink(l);
            continue;
        }
        if (c == 0x03) { // Ctrl-C: abandon the line
            Line l;
            l.interrupted = true;
            reset();
            if (echo) echo("^C\r\n");
            sink(l);
            continue;
        }
        if (c == 0x08 || c == 0x7f) {
            if (!text_.empty() && !overlong_) {
                text_.pop_back();
                if (echo) echo("\b \b");
            }
            continue;
        }
        if (c < 0x20 || c > 0x7e) { // control bytes, binary noise, non-ASCII
            if (c != '\t') {
                ++non_printable_;
                continue;
            }
        }
        if (overlong_) continue;
        if (text_.size() >= max_line_) {
            overlong_ = true;
            text_.clear();
            text_.shrink_to_fit();
            continue;
        }
        text_.push_back(c == '\t' ? ' ' : ch);
        if (echo) echo(std::string_view(&ch, 1));
    }
}

} // namespace rfcam::console
