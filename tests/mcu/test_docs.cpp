// SPDX-License-Identifier: MIT
// The protocol document and the headers must agree: hash, message ids, limits.
#include <core/rfc_core.h>
#include <doctest/doctest.h>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

TEST_CASE("docs/mcu-protocol.md states the current protocol hash and every message id") {
    std::ifstream in(RFCAM_SOURCE_DIR "/docs/mcu-protocol.md");
    REQUIRE(in.good());
    std::stringstream ss;
    ss << in.rdbuf();
    const std::string doc = ss.str();
    char hash[16];
    std::snprintf(hash, sizeof hash, "0x%08X", rfc_proto_hash());
    INFO("expected hash " << hash);
    CHECK(doc.find(hash) != std::string::npos);
    CHECK(doc.find("RFC_PROTO_VERSION = " + std::to_string(RFC_PROTO_VERSION)) != std::string::npos);
    for (const char* id : {"0x01", "0x02", "0x03", "0x04", "0x05", "0x06", "0x07", "0x08", "0x09",
                           "0x0A", "0x0B", "0x80", "0x81", "0x82", "0xC0", "0xC1", "0xC2", "0xC3"}) {
        INFO(id);
        CHECK(doc.find(std::string("| ") + id) != std::string::npos);
    }
}
