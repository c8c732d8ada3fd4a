// SPDX-License-Identifier: MIT
// Stream server: 50 clients with one that reads nothing, bad requests of every kind, the server keeps serving.
#include "daemon.hpp"
#include "daemon_test_util.hpp"

#include <atomic>
#include <chrono>
#include <thread>

using namespace rfcam;
using namespace rfcam::daemon;

namespace {

using dtest::start_daemon;

std::uint16_t error_code(const proto::Message& m) {
    return m.payload.size() >= 2 ? static_cast<std::uint16_t>(m.payload[0] | (m.payload[1] << 8)) : 0;
}

} // namespace

TEST_CASE("server: 50 clients - one reading nothing - the others keep the full rate") {
    auto d = start_daemon("max_clients = 51\nsend_timeout_ms = 60000\n");
    const int port = d->port();
    // The one that reads nothing asks for the biggest frames (raw labels, confidence, M1).
    proto::StreamClient stuck;
    REQUIRE(stuck.connect("127.0.0.1", port) == "");
    std::vector<std::uint8_t> big;
    proto::put_frame_options(big, {proto::ENC_RAW, proto::OPT_CONFIDENCE | proto::OPT_M1, proto::ENC_RAW});
    stuck.send(proto::SUBSCRIBE, big);

    constexpr int kReaders = 49;
    std::vector<std::unique_ptr<proto::StreamClient>> readers;
    for (int i = 0; i < kReaders; ++i) {
        readers.push_back(std::make_unique<proto::StreamClient>());
        REQUIRE(readers.back()->connect("127.0.0.1", port) == "");
    }
    // One more fits (51); the next takes the slot above the limit, where
    // STATUS and PING are answered (to see why the sensor is full) and
    // anything else is BUSY; the one after that is turned away with BUSY.
    proto::StreamClient extra, admin, refused;
    REQUIRE(extra.connect("127.0.0.1", port) == "");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    REQUIRE(admin.connect("127.0.0.1", port) == "");
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    REQUIRE(refused.connect("127.0.0.1", port) == "");
    proto::Message busy;
    REQUIRE(refused.read(busy, 3000) == "");
    CHECK(busy.header.type == proto::ERROR);
    CHECK(error_code(busy) == proto::E_BUSY);
    proto::Message st;
    admin.send(proto::GET_STATUS);
    REQUIRE(admin.read(st, 3000) == "");
    CHECK(st.header.type == proto::STATUS);
    admin.send(proto::SUBSCRIBE, big);
    REQUIRE(admin.read(busy, 3000) == "");
    CHECK(error_code(busy) == proto::E_BUSY);
    extra.close();

    std::atomic<bool> stop{false};
    std::vector<int> received(kReaders, 0), skipped(kReaders, 0);
    std::vector<std::thread> threads;
    for (int i = 0; i < kReaders; ++i)
        threads.emplace_back([&, i] {
            std::vector<std::uint8_t> opts;
            proto::put_frame_options(opts, {proto::ENC_RLE, 0, proto::ENC_RAW});
            readers[i]->send(proto::SUBSCRIBE, opts);
            for (int n = 0; n < 10000 && !stop; ++n) {
                proto::Message m;
                if (!readers[i]->read(m, 500).empty()) continue;
                if (m.header.type != proto::EDGE_FRAME) continue;
                proto::FrameMeta meta;
                std::vector<proto::Section> s;
                if (proto::parse_edge_frame(m.payload, meta, s).empty()) {
                    ++received[i];
                    skipped[i] += static_cast<int>(meta.skipped);
                }
            }
        });
    std::this_thread::sleep_for(std::chrono::milliseconds(500)); // subscriptions in place
    const std::uint64_t published0 = d->health().frames_published;
#ifdef NDEBUG
    std::this_thread::sleep_for(std::chrono::seconds(3));
#else
    std::this_thread::sleep_for(std::chrono::seconds(12));
#endif
    const std::uint64_t published = d->health().frames_published - published0;
    stop = true;
    for (auto& t : threads) t.join();
    INFO(d->status_json());
#ifdef NDEBUG
    CHECK(published >= 40); // ~20 fps for 3 s: the pipeline did not slow down
#else
    CHECK(published >= 3); // unoptimized with sanitizers the rig renders far slower; the ratio below still holds
#endif
    int worst = 1 << 30;
    for (int i = 0; i < kReaders; ++i) worst = std::min(worst, received[i]);
    CHECK(worst >= static_cast<int>(published * 9 / 10));
    CHECK(d->health().frames_skipped_clients > 0); // the stuck client skipped, nobody else had to
}

TEST_CASE("server: malformed - oversized - truncated and unknown requests - the server keeps serving") {
    auto d = start_daemon("max_request_bytes = 1024\nidle_timeout_ms = 1000\n");
    const int port = d->port();
    auto reply_of = [](const std::vector<std::uint8_t>& bytes) {
        proto::Message m;
        if (bytes.size() >= proto::kHeaderBytes) {
            m.header = proto::get_header(bytes.data());
            m.payload.assign(bytes.begin() + proto::kHeaderBytes, bytes.end());
        }
        return m;
    };
    SUBCASE("bad magic: error reply - connection closed") {
        const int fd = dtest::raw_connect(port);
        const char junk[] = "GET / HTTP/1.1\r\nHost: x\r\n\r\n";
        ::send(fd, junk, sizeof junk - 1, 0);
        auto m = reply_of(dtest::read_until_close(fd));
        CHECK(m.header.type == proto::ERROR);
        CHECK(error_code(m) == proto::E_BAD_MAGIC);
        ::close(fd);
    }
    SUBCASE("oversized: error reply - connection closed") {
        const int fd = dtest::raw_connect(port);
        auto h = dtest::header_bytes(proto::kMagic, 1, proto::PING, 7, 100'000'000);
        ::send(fd, h.data(), h.size(), 0);
        auto m = reply_of(dtest::read_until_close(fd));
        CHECK(error_code(m) == proto::E_TOO_LARGE);
        CHECK(m.header.request_id == 7);
        ::close(fd);
    }
    SUBCASE("wrong version: error reply - closed") {
        const int fd = dtest::raw_connect(port);
        auto h = dtest::header_bytes(proto::kMagic, 9, proto::PING, 1, 0);
        ::send(fd, h.data(), h.size(), 0);
        CHECK(error_code(reply_of(dtest::read_until_close(fd))) == proto::E_BAD_VERSION);
        ::close(fd);
    }
    SUBCASE("truncated: half a header - then silence: an ERROR timeout - closed by the idle limit") {
        const int fd = dtest::raw_connect(port);
        auto h = dtest::header_bytes(proto::kMagic, 1, proto::GET_STATUS, 1, 10);
        ::send(fd, h.data(), 9, 0);
        const auto t0 = std::chrono::steady_clock::now();
        auto m = reply_of(dtest::read_until_close(fd));
        CHECK(m.header.type == proto::ERROR);
        CHECK(error_code(m) == proto::E_TIMEOUT);
        CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(3));
        ::close(fd);
    }
    SUBCASE("unknown type and bad options: error replies - the connection stays usable") {
        proto::StreamClient c;
        REQUIRE(c.connect("127.0.0.1", port) == "");
        c.send(0x1234);
        proto::Message m;
        REQUIRE(c.read(m, 3000) == "");
        CHECK(error_code(m) == proto::E_UNKNOWN_TYPE);
        c.send(proto::GET_FRAME, {9, 0, 0, 0});
        REQUIRE(c.read(m, 3000) == "");
        CHECK(error_code(m) == proto::E_BAD_PAYLOAD);
        c.send(proto::SUBSCRIBE, {1, 2, 3});
        REQUIRE(c.read(m, 3000) == "");
        CHECK(error_code(m) == proto::E_BAD_PAYLOAD);
        c.send(proto::PING, {1, 2, 3});
        REQUIRE(c.read(m, 3000) == "");
        CHECK(m.header.type == proto::PONG);
        CHECK(m.payload == std::vector<std::uint8_t>{1, 2, 3});
    }
    SUBCASE("random bytes on many connections") {
        std::uint64_t x = 88172645463325252ull;
        for (int i = 0; i < 20; ++i) {
            const int fd = dtest::raw_connect(port);
            std::vector<std::uint8_t> junk(1 + i * 37);
            for (auto& b : junk) x ^= x << 13, x ^= x >> 7, x ^= x << 17, b = static_cast<std::uint8_t>(x);
            if (i % 2) { // a valid magic and version, then garbage
                auto h = dtest::header_bytes(proto::kMagic, 1, static_cast<std::uint16_t>(x), 1, static_cast<std::uint32_t>(junk.size()));
                ::send(fd, h.data(), h.size(), MSG_NOSIGNAL);
            }
            ::send(fd, junk.data(), junk.size(), MSG_NOSIGNAL);
            ::close(fd);
        }
    }
    // Whatever came before, a well-behaved client still gets frames and status.
    proto::StreamClient ok;
    REQUIRE(ok.connect("127.0.0.1", port) == "");
    std::string status;
    REQUIRE(ok.request_json(proto::GET_STATUS, status) == "");
    CHECK(status.find("\"frames_published\"") != std::string::npos);
    const std::uint32_t id = ok.send(proto::GET_FRAME, {proto::ENC_PNG, 0, 0, 0});
    proto::Message f;
    REQUIRE(ok.read(f, 5000) == "");
    CHECK(f.header.request_id == id);
    REQUIRE(f.header.type == proto::EDGE_FRAME);
    proto::FrameMeta meta;
    std::vector<proto::Section> s;
    REQUIRE(proto::parse_edge_frame(f.payload, meta, s) == "");
    Plane<std::uint8_t> labels;
    REQUIRE(s.size() == 1);
    CHECK(proto::decode_labels(meta, s[0], labels) == "");
    CHECK(labels.width() == 320);
}

TEST_CASE("server: with a token - requests before HELLO or with a wrong token are refused") {
    auto d = start_daemon("token = \"s3cret\"\n");
    proto::StreamClient a, b, c;
    REQUIRE(a.connect("127.0.0.1", d->port()) == "");
    std::string json;
    CHECK(a.request_json(proto::GET_STATUS, json).find("unauthorized") == 0);
    REQUIRE(b.connect("127.0.0.1", d->port()) == "");
    CHECK(b.hello("guess").find("unauthorized") == 0);
    REQUIRE(c.connect("127.0.0.1", d->port()) == "");
    REQUIRE(c.hello("s3cret") == "");
    CHECK(c.request_json(proto::GET_INFO, json) == "");
    CHECK(json.find("\"hue_deg\"") != std::string::npos);
}

TEST_CASE("codec: RLE round trip and bad RLE rejected") {
    std::vector<std::uint8_t> px(1000, 0);
    px[10] = 3, px[11] = 3, px[999] = 8;
    std::vector<std::uint8_t> enc, dec;
    proto::rle_encode(px, enc);
    CHECK(enc.size() < 20);
    REQUIRE(proto::rle_decode(enc, px.size(), dec) == "");
    CHECK(dec == px);
    CHECK(proto::rle_decode(enc, px.size() - 1, dec) != "");
    std::vector<std::uint8_t> bad{1, 0x80};
    CHECK(proto::rle_decode(bad, 10, dec) != "");
}

namespace {

/// An EDGE_FRAME payload of w x h with a label section and, when given, an M1 section.
std::vector<std::uint8_t> crafted_frame(std::uint16_t w, std::uint16_t h, std::uint8_t label_enc,
                                        const std::vector<std::uint8_t>& labels, int m1_enc = -1,
                                        const std::vector<std::uint8_t>& m1 = {}) {
    proto::FrameMeta meta;
    meta.frame_id = 7;
    meta.width = w;
    meta.height = h;
    std::vector<std::uint8_t> p;
    proto::put_frame_meta(p, meta, m1_enc < 0 ? 1 : 2);
    proto::put_section(p, proto::SEC_LABELS, label_enc, labels);
    if (m1_enc >= 0) proto::put_section(p, proto::SEC_M1, static_cast<std::uint8_t>(m1_enc), m1);
    return p;
}

} // namespace

TEST_CASE("codec: crafted EDGE_FRAMEs (empty PNG, size 0, wrong sizes) are one-line errors, never a crash") {
    proto::DecodedFrame f;
    // A good frame decodes, with every encoding.
    std::vector<std::uint8_t> px(4 * 3, 0);
    px[5] = 2;
    REQUIRE(proto::decode_edge_frame(crafted_frame(4, 3, proto::ENC_RAW, px), f) == "");
    CHECK(f.labels.width() == 4);
    CHECK(f.labels.height() == 3);
    CHECK(f.labels.at(1, 1) == 2);
    CHECK(f.m1.width == 0);
    std::vector<std::uint8_t> png;
    Plane<std::uint8_t> plane(4, 3);
    std::copy(px.begin(), px.end(), plane.data());
    REQUIRE(proto::png_encode_gray(plane.view(), png) == "");
    ColorImage rgb(4, 3);
    rgb.at(2, 1)[0] = 200;
    std::vector<std::uint8_t> rgb_png;
    REQUIRE(proto::png_encode_rgb(rgb, rgb_png) == "");
    REQUIRE(proto::decode_edge_frame(crafted_frame(4, 3, proto::ENC_PNG, png, proto::ENC_PNG, rgb_png), f) == "");
    CHECK(f.labels.at(1, 1) == 2);
    REQUIRE(f.m1.width == 4);
    CHECK(f.m1.at(2, 1)[0] == 200);

    struct Case {
        std::vector<std::uint8_t> payload;
        std::string expect;
    } cases[] = {
        // An empty PNG section: cv::imdecode threw (uncaught) before.
        {crafted_frame(4, 3, proto::ENC_PNG, {}), "labels: png: empty section"},
        {crafted_frame(4, 3, proto::ENC_RAW, px, proto::ENC_PNG, {}), "m1: png: empty section"},
        {crafted_frame(4, 3, proto::ENC_PNG, {1, 2, 3, 4, 5}), "labels: png: cannot decode (5 bytes)"},
        {crafted_frame(4, 3, proto::ENC_RAW, px, proto::ENC_PNG, {0x89, 'P', 'N', 'G'}), "m1: png: cannot decode (4 bytes)"},
        // Width or height 0: memcpy(nullptr, ..., 0) before.
        {crafted_frame(0, 3, proto::ENC_RAW, {}), "frame size 0x3 in the metadata"},
        {crafted_frame(4, 0, proto::ENC_RLE, {}), "frame size 4x0 in the metadata"},
        {crafted_frame(0, 0, proto::ENC_PNG, png), "frame size 0x0 in the metadata"},
        // Sizes that disagree with the metadata.
        {crafted_frame(5, 3, proto::ENC_PNG, png), "labels: PNG is 4x3, the metadata says 5x3"},
        {crafted_frame(4, 3, proto::ENC_RAW, px, proto::ENC_PNG, [] {
             ColorImage big(8, 8);
             std::vector<std::uint8_t> b;
             REQUIRE(proto::png_encode_rgb(big, b) == "");
             return b;
         }()),
         "m1: PNG is 8x8, the metadata says 4x3"},
        {crafted_frame(4, 3, proto::ENC_RAW, px, proto::ENC_RAW, std::vector<std::uint8_t>(5)), "m1: 5 bytes, expected 36"},
        {crafted_frame(4, 3, proto::ENC_RAW, std::vector<std::uint8_t>(11)), "labels: 11 bytes, expected 12"},
        {crafted_frame(4, 3, 9, px), "labels: unknown encoding 9"},
        {std::vector<std::uint8_t>{1, 2}, "edge frame shorter than its meta_bytes field"},
    };
    for (const Case& c : cases) {
        CAPTURE(c.expect);
        const std::string e = proto::decode_edge_frame(c.payload, f);
        CHECK(e.find(c.expect) == 0);
        CHECK(e.find('\n') == std::string::npos);
    }
    // No label section at all.
    proto::FrameMeta meta;
    meta.width = 4;
    meta.height = 3;
    std::vector<std::uint8_t> none;
    proto::put_frame_meta(none, meta, 0);
    CHECK(proto::decode_edge_frame(none, f) == "the frame had no label section");
    // The plain decoders refuse too.
    Plane<std::uint8_t> labels;
    CHECK(proto::png_decode_gray({}, labels) == "png: empty section");
    ColorImage m1;
    CHECK(proto::png_decode_rgb({}, m1) == "png: empty section");
}
