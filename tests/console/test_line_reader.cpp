// SPDX-License-Identifier: MIT
// LineReader: CR, LF, CRLF, partial lines, the length limit, non-printable bytes, backspace.
#include "line_reader.hpp"

#include <doctest/doctest.h>

#include <vector>

using rfcam::console::LineReader;

namespace {
std::vector<LineReader::Line> lines_of(LineReader& r, std::string_view bytes) {
    std::vector<LineReader::Line> out;
    r.feed(bytes, [&](const LineReader::Line& l) { out.push_back(l); });
    return out;
}
} // namespace

TEST_CASE("CR, LF and CRLF each end one line - partial lines wait") {
    LineReader r;
    auto l = lines_of(r, "a\rb\nc\r\nd");
    REQUIRE(l.size() == 3);
    CHECK(l[0].text == "a");
    CHECK(l[1].text == "b");
    CHECK(l[2].text == "c");
    CHECK(r.pending() == 1);
    l = lines_of(r, "ef\r");
    REQUIRE(l.size() == 1);
    CHECK(l[0].text == "def");
    l = lines_of(r, "\n\r\r"); // the LF belongs to the CR before it; then two empty lines
    CHECK(l.size() == 2);
}

TEST_CASE("an overlong line is discarded as one, and the next line is fine") {
    LineReader r(16);
    auto l = lines_of(r, std::string(1000, 'x') + "\nok\n");
    REQUIRE(l.size() == 2);
    CHECK(l[0].overlong);
    CHECK(l[0].text.empty());
    CHECK(l[1].text == "ok");
    CHECK_FALSE(l[1].overlong);
}

TEST_CASE("non-printable bytes are dropped and counted - backspace edits - tab is a space") {
    LineReader r;
    const char noisy[] = {'s', '\x01', 't', '\xff', '\x80', 'a', '\0', 't', 'x', '\x7f', 'u', 's', '\t', 'x', '\n'};
    auto l = lines_of(r, std::string_view(noisy, sizeof noisy));
    REQUIRE(l.size() == 1);
    CHECK(l[0].text == "status x");
    CHECK(l[0].non_printable == 4); // DEL erased the x
    l = lines_of(r, "abc\x03");
    REQUIRE(l.size() == 1);
    CHECK(l[0].interrupted);
}
