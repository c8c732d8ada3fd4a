// SPDX-License-Identifier: MIT
// Framing tests: CRC, COBS, and the decoder against corrupted, truncated and random bytes.
#include <doctest/doctest.h>
#include <rfc_frame.h>
#include <host/rfc_sim.hpp>

#include <array>
#include <random>
#include <vector>

namespace {

std::vector<uint8_t> encode(uint8_t type, uint8_t seq, const std::vector<uint8_t>& payload) {
    std::vector<uint8_t> out(RFC_WIRE_MAX);
    size_t n = rfc_frame_encode(type, seq, payload.data(), payload.size(), out.data(), out.size());
    out.resize(n);
    return out;
}

struct Sink {
    rfc_decoder dec{};
    std::vector<rfc_frame> frames;
    Sink() { rfc_decoder_init(&dec); }
    void feed(const std::vector<uint8_t>& bytes) {
        rfc_frame f;
        for (uint8_t b : bytes)
            if (rfc_decoder_feed(&dec, b, &f)) frames.push_back(f);
    }
    uint32_t errors() const {
        return dec.stats.crc_errors + dec.stats.cobs_errors + dec.stats.length_errors +
               dec.stats.overflows;
    }
};

} // namespace

TEST_CASE("CRC-16/CCITT-FALSE matches its check value") {
    const uint8_t msg[] = {'1', '2', '3', '4', '5', '6', '7', '8', '9'};
    CHECK(rfc_crc16(msg, sizeof msg, RFC_CRC16_INIT) == 0x29B1);
}

TEST_CASE("COBS round-trips any bytes and never emits a zero") {
    std::mt19937 rng(1);
    for (size_t len = 0; len < 600; len += (len < 300 ? 1 : 37)) {
        std::vector<uint8_t> in(len);
        for (auto& b : in) b = (static_cast<uint32_t>(rng()) % 4 == 0) ? 0 : static_cast<uint8_t>(static_cast<uint32_t>(rng()));
        std::vector<uint8_t> enc(len + len / 254 + 2), dec(len + 1);
        size_t n = rfc_cobs_encode(in.data(), len, enc.data());
        CHECK(n <= len + len / 254 + 1);
        for (size_t i = 0; i < n; ++i) REQUIRE(enc[i] != 0);
        int m = rfc_cobs_decode(enc.data(), n, dec.data());
        REQUIRE(m == static_cast<int>(len));
        CHECK(std::equal(in.begin(), in.end(), dec.begin()));
    }
}

TEST_CASE("frames of every payload length decode to what was sent") {
    Sink s;
    for (unsigned len = 0; len <= RFC_MAX_PAYLOAD; ++len) {
        std::vector<uint8_t> p(len);
        for (unsigned i = 0; i < len; ++i) p[i] = static_cast<uint8_t>(i * 7u); // has zeros
        s.feed(encode(0x42, static_cast<uint8_t>(len), p));
    }
    REQUIRE(s.frames.size() == RFC_MAX_PAYLOAD + 1);
    for (unsigned len = 0; len <= RFC_MAX_PAYLOAD; ++len) {
        const auto& f = s.frames[len];
        CHECK(f.type == 0x42);
        CHECK(f.seq == len);
        REQUIRE(f.len == len);
        for (unsigned i = 0; i < len; ++i) CHECK(f.payload[i] == static_cast<uint8_t>(i * 7u));
    }
    CHECK(s.errors() == 0);
    CHECK(rfc_frame_encode(1, 1, nullptr, RFC_MAX_PAYLOAD + 1, nullptr, RFC_WIRE_MAX) == 0);
}

TEST_CASE("every single-byte corruption is rejected, counted, and the next frame decodes") {
    const auto good = encode(0x03, 9, std::vector<uint8_t>(49, 0x11));
    for (size_t pos = 1; pos + 1 < good.size(); ++pos) {
        for (uint8_t flip : {uint8_t{0x01}, uint8_t{0x80}, uint8_t{0xFF}}) {
            auto bad = good;
            bad[pos] = static_cast<uint8_t>(bad[pos] ^ flip);
            Sink s;
            s.feed(bad);
            s.feed(good);
            // CRC-16 catches every error burst up to 16 bits; a byte turned into 0 splits the
            // frame into two invalid pieces instead.
            REQUIRE(s.frames.size() == 1);
            CHECK(s.frames[0].seq == 9);
            CHECK(s.errors() >= 1);
        }
    }
}

TEST_CASE("truncated frames are counted and do not swallow the following frame") {
    const auto good = encode(0x05, 3, std::vector<uint8_t>(20, 0xA5));
    for (size_t cut = 2; cut < good.size() - 1; ++cut) {
        Sink s;
        s.feed(std::vector<uint8_t>(good.begin(), good.begin() + static_cast<std::ptrdiff_t>(cut)));
        s.feed(good);
        REQUIRE(s.frames.size() == 1);
        CHECK(s.frames[0].seq == 3);
        CHECK(s.errors() == 1);
    }
}

TEST_CASE("random garbage never crashes, is counted, and frames between it all arrive") {
    std::mt19937 rng(7);
    Sink s;
    std::vector<uint8_t> junk(200000);
    for (auto& b : junk) b = static_cast<uint8_t>(static_cast<uint32_t>(rng()));
    s.feed(junk);
    CHECK(s.errors() > 0);
    const size_t before = s.frames.size(); // a random valid frame is possible, but rare
    CHECK(before <= 1);
    unsigned sent = 0;
    for (unsigned k = 0; k < 500; ++k) {
        std::vector<uint8_t> g(static_cast<uint32_t>(rng()) % 100);
        for (auto& b : g) b = static_cast<uint8_t>(static_cast<uint32_t>(rng()) | 1u); // no zeros: worst case
        s.feed(g);
        s.feed(encode(0x07, static_cast<uint8_t>(k), {static_cast<uint8_t>(k)}));
        ++sent;
    }
    REQUIRE(s.frames.size() - before == sent);
    for (unsigned k = 0; k < sent; ++k) CHECK(s.frames[before + k].payload[0] == static_cast<uint8_t>(k));
}

TEST_CASE("an over-long block is dropped as one overflow") {
    Sink s;
    s.feed(std::vector<uint8_t>(1000, 0x55));
    s.feed(encode(0x02, 1, {}));
    CHECK(s.dec.stats.overflows == 1);
    REQUIRE(s.frames.size() == 1);
}

TEST_CASE("a length field that disagrees with the frame size is a length error") {
    uint8_t raw[8] = {4, 1, 0x02, 0xAA, 0xBB}; // says 4 bytes of payload, carries 2
    uint16_t crc = rfc_crc16(raw, 5, RFC_CRC16_INIT);
    rfc_put_u16(raw + 5, crc);
    std::vector<uint8_t> wire(16);
    wire[0] = 0;
    size_t n = rfc_cobs_encode(raw, 7, wire.data() + 1);
    wire[n + 1] = 0;
    wire.resize(n + 2);
    Sink s;
    s.feed(wire);
    CHECK(s.frames.empty());
    CHECK(s.dec.stats.length_errors == 1);
}

TEST_CASE("the protocol hash is stable within a build and nonzero") {
    CHECK(rfc_proto_hash() == rfc_proto_hash());
    CHECK(rfc_proto_hash() != 0);
}

TEST_CASE("STOP and CLEAR_FAULT check their length: STOP stops anyway, CLEAR_FAULT keeps the fault") {
    rfcam::mcu::SimMcu mcu;
    rfc_decoder host;
    rfc_decoder_init(&host);
    auto send = [&](std::uint8_t type, std::uint8_t seq, std::vector<std::uint8_t> payload) {
        std::uint8_t wire[RFC_WIRE_MAX];
        const std::size_t n = rfc_frame_encode(type, seq, payload.data(), payload.size(), wire, sizeof wire);
        REQUIRE(n > 0);
        mcu.host_write({wire, n});
        mcu.advance_us(10);
        rfc_frame f{};
        std::uint8_t status = 0xFF;
        for (std::uint8_t b : mcu.host_read())
            if (rfc_decoder_feed(&host, b, &f) && f.type == RFC_MSG_ACK && f.seq == seq) status = f.payload[0];
        return status;
    };
    // A fault latched by the core (as the host-silence safety would).
    mcu.core().fault = RFC_FAULT_HOST_SILENT;
    CHECK(send(RFC_CMD_CLEAR_FAULT, 1, {0x00}) == RFC_E_LENGTH);
    CHECK(mcu.core().fault == RFC_FAULT_HOST_SILENT);
    CHECK(send(RFC_CMD_CLEAR_FAULT, 2, {}) == RFC_OK);
    CHECK(mcu.core().fault == RFC_FAULT_NONE);
    CHECK(send(RFC_CMD_STOP, 3, {0x01, 0x02}) == RFC_E_LENGTH);
    CHECK(mcu.lit_mask() == 0);
    CHECK(send(RFC_CMD_STOP, 4, {}) == RFC_OK);
}
