// SPDX-License-Identifier: MIT
// The virtual rig's scene.toml reader: any text either gets a one-line error
// naming the source, or parses into a configuration whose written form
// parses again to the same written form.
#include "fuzz_check.hpp"
#include "rfcam/rig/capture.hpp"

#include <cstdint>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    rfcam::sim::SimConfig a;
    const std::string err = rfcam::sim::parse_config_toml(text, "fuzz.toml", a);
    if (!err.empty()) {
        FUZZ_CHECK(err.rfind("fuzz.toml", 0) == 0);
        FUZZ_CHECK(err.find('\n') == std::string::npos);
        return 0;
    }
    const std::string once = rfcam::sim::config_to_toml(a, nullptr);
    rfcam::sim::SimConfig b;
    const std::string err2 = rfcam::sim::parse_config_toml(once, "written.toml", b);
    if (!err2.empty()) std::fprintf(stderr, "written back:\n%s\nrejected: %s\n", once.c_str(), err2.c_str());
    FUZZ_CHECK(err2.empty());
    FUZZ_CHECK(rfcam::sim::config_to_toml(b, nullptr) == once);
    return 0;
}
