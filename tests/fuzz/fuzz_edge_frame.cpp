// SPDX-License-Identifier: MIT
// The client-side EDGE_FRAME decoder (what `rfcam get` does with a frame):
// any payload either gets one printable line of error, or decodes into a
// label map (and M1 image) of exactly the metadata's size, made of sections
// that lie inside the payload; the decoded frame re-encoded (raw, RLE and
// PNG labels; raw and PNG M1) decodes to the same value.
#include "fuzz_check.hpp"
#include "image_io.hpp"
#include "protocol.hpp"

#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

namespace proto = rfcam::proto;

namespace {

bool same_meta(const proto::FrameMeta& a, const proto::FrameMeta& b) {
    return a.frame_id == b.frame_id && a.m1_sequence == b.m1_sequence && a.m2_sequence == b.m2_sequence &&
           a.m1_mcu_counter == b.m1_mcu_counter && a.m2_mcu_counter == b.m2_mcu_counter &&
           a.m1_timestamp_ns == b.m1_timestamp_ns && a.m2_timestamp_ns == b.m2_timestamp_ns && a.newest == b.newest &&
           a.n_leds == b.n_leds && a.width == b.width && a.height == b.height && a.extraction_us == b.extraction_us &&
           a.published_ns == b.published_ns && a.dropped_frames == b.dropped_frames && a.skipped == b.skipped;
}

bool same_labels(const rfcam::Plane<std::uint8_t>& a, const rfcam::Plane<std::uint8_t>& b) {
    if (a.width() != b.width() || a.height() != b.height()) return false;
    for (int y = 0; y < a.height(); ++y)
        if (std::memcmp(&a.at(0, y), &b.at(0, y), static_cast<std::size_t>(a.width())) != 0) return false;
    return true;
}

bool same_m1(const rfcam::ColorImage& a, const rfcam::ColorImage& b) {
    return a.width == b.width && a.height == b.height && a.pixels == b.pixels;
}

/// A frame of `f`'s metadata with its labels and M1 in the given encodings, decoded again.
void check_reencoded(const proto::DecodedFrame& f, std::uint8_t label_encoding, std::uint8_t m1_encoding) {
    const rfcam::Plane<std::uint8_t>& labels = f.labels;
    std::vector<std::uint8_t> label_bytes, m1_bytes;
    const std::span<const std::uint8_t> raw(labels.data(), static_cast<std::size_t>(labels.width()) * labels.height());
    if (label_encoding == proto::ENC_RAW) label_bytes.assign(raw.begin(), raw.end());
    if (label_encoding == proto::ENC_RLE) proto::rle_encode(raw, label_bytes);
    if (label_encoding == proto::ENC_PNG) FUZZ_CHECK(proto::png_encode_gray(labels.view(), label_bytes).empty());
    const bool m1 = f.m1.width > 0;
    if (m1 && m1_encoding == proto::ENC_RAW) m1_bytes = f.m1.pixels;
    if (m1 && m1_encoding == proto::ENC_PNG) FUZZ_CHECK(proto::png_encode_rgb(f.m1, m1_bytes).empty());
    std::vector<std::uint8_t> payload;
    proto::put_frame_meta(payload, f.meta, m1 ? 2 : 1);
    proto::put_section(payload, proto::SEC_LABELS, label_encoding, label_bytes);
    if (m1) proto::put_section(payload, proto::SEC_M1, m1_encoding, m1_bytes);
    proto::DecodedFrame g;
    const std::string err = proto::decode_edge_frame(payload, g);
    if (!err.empty()) std::fprintf(stderr, "re-encoded frame (labels %d, m1 %d) rejected: %s\n", label_encoding, m1_encoding, err.c_str());
    FUZZ_CHECK(err.empty());
    FUZZ_CHECK(same_meta(f.meta, g.meta));
    FUZZ_CHECK(same_labels(f.labels, g.labels));
    FUZZ_CHECK(same_m1(f.m1, g.m1));
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::span<const std::uint8_t> payload(data, size);
    proto::FrameMeta meta;
    std::vector<proto::Section> sections;
    const std::string parse_err = proto::parse_edge_frame(payload, meta, sections);
    if (parse_err.empty()) {
        // Every section lies inside the payload, after the metadata, in order and without overlap.
        const std::uint32_t meta_bytes = static_cast<std::uint32_t>(data[0]) | (static_cast<std::uint32_t>(data[1]) << 8) |
                                         (static_cast<std::uint32_t>(data[2]) << 16) | (static_cast<std::uint32_t>(data[3]) << 24);
        FUZZ_CHECK(meta_bytes >= proto::kMetaBytes && meta_bytes <= size - 4);
        const std::uint8_t* next = data + 4 + meta_bytes;
        for (const proto::Section& s : sections) {
            FUZZ_CHECK(s.data.data() >= next + 8);
            FUZZ_CHECK(s.data.data() + s.data.size() <= data + size);
            next = s.data.data() + s.data.size();
        }
    }
    proto::DecodedFrame f;
    const std::string err = proto::decode_edge_frame(payload, f);
    if (!err.empty()) {
        if (!one_printable_line(err)) std::fprintf(stderr, "error: %s\n", err.c_str());
        FUZZ_CHECK(one_printable_line(err));
        if (!parse_err.empty()) FUZZ_CHECK(err == parse_err);
        return 0;
    }
    FUZZ_CHECK(parse_err.empty());
    FUZZ_CHECK(same_meta(f.meta, meta));
    FUZZ_CHECK(f.meta.width >= 1 && f.meta.height >= 1);
    FUZZ_CHECK(f.labels.width() == f.meta.width && f.labels.height() == f.meta.height);
    FUZZ_CHECK(static_cast<std::int64_t>(f.meta.width) * f.meta.height <= rfcam::kMaxImagePixels);
    FUZZ_CHECK(f.m1.width == 0 || (f.m1.width == f.meta.width && f.m1.height == f.meta.height &&
                                   f.m1.pixels.size() == static_cast<std::size_t>(f.m1.width) * f.m1.height * 3));
    int label_sections = 0;
    for (const proto::Section& s : sections) label_sections += s.kind == proto::SEC_LABELS;
    FUZZ_CHECK(label_sections == 1);
    // The round trips: every encoding a server may send.
    check_reencoded(f, proto::ENC_RAW, proto::ENC_RAW);
    check_reencoded(f, proto::ENC_RLE, proto::ENC_PNG);
    if (static_cast<std::int64_t>(f.meta.width) * f.meta.height <= 4096) check_reencoded(f, proto::ENC_PNG, proto::ENC_RAW);
    return 0;
}
