// SPDX-License-Identifier: MIT
// The rig file reader ([[led]], [extractor.*], [noise]): any text either gets
// a one-line error naming the source, or parses into a rig whose written form
// parses again to the same written form (parse, write, parse: same value).
#include "fuzz_check.hpp"
#include "rig_file.hpp"

#include <cstdint>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    rfcam::RigFile a;
    const std::string err = rfcam::parse_rig_toml(text, "fuzz.toml", a);
    if (!err.empty()) {
        FUZZ_CHECK(err.rfind("fuzz.toml", 0) == 0);
        FUZZ_CHECK(err.find('\n') == std::string::npos);
        return 0;
    }
    const std::string once = rfcam::rig_to_toml(a, true);
    rfcam::RigFile b;
    const std::string err2 = rfcam::parse_rig_toml(once, "written.toml", b);
    if (!err2.empty()) std::fprintf(stderr, "written back:\n%s\nrejected: %s\n", once.c_str(), err2.c_str());
    FUZZ_CHECK(err2.empty());
    FUZZ_CHECK(rfcam::rig_to_toml(b, true) == once);
    return 0;
}
