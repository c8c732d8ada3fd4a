// SPDX-License-Identifier: MIT
// The console's line reader: any byte stream, cut into chunks at the bytes'
// own say, gives lines of printable ASCII within the limit, never holds more
// than the limit pending, and gives the same lines however it is cut.
#include "fuzz_check.hpp"
#include "line_reader.hpp"

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace {

std::vector<std::string> lines_of(std::string_view bytes, std::size_t chunk) {
    constexpr std::size_t kMax = 64;
    rfcam::console::LineReader r(kMax);
    std::vector<std::string> out;
    auto sink = [&](const rfcam::console::LineReader::Line& l) {
        FUZZ_CHECK(l.text.size() <= kMax);
        for (char c : l.text) FUZZ_CHECK(c >= 0x20 && c <= 0x7e);
        FUZZ_CHECK(!(l.overlong && !l.text.empty()));
        out.push_back((l.overlong ? "!" : l.interrupted ? "^" : "") + l.text);
    };
    for (std::size_t i = 0; i < bytes.size(); i += chunk) {
        r.feed(bytes.substr(i, chunk), sink);
        FUZZ_CHECK(r.pending() <= kMax);
    }
    return out;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::size_t chunk = 1 + data[0] % 17;
    const std::string_view bytes(reinterpret_cast<const char*>(data + 1), size - 1);
    const auto whole = lines_of(bytes, bytes.size() + 1);
    FUZZ_CHECK(lines_of(bytes, chunk) == whole);
    return 0;
}
