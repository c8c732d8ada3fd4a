// SPDX-License-Identifier: MIT
// A published edge frame: label map, optional confidence and M1, metadata, and its encodings (made once per frame).
#pragma once

#include "protocol.hpp"

#include <atomic>
#include <vector>

namespace rfcam::daemon {

/// The encodings a frame can carry, as bits (what a client's FrameOptions needs).
enum EncodingBit : unsigned {
    NEED_RLE = 1u,    // labels as RLE
    NEED_PNG = 2u,    // labels as PNG
    NEED_M1_PNG = 4u, // M1 as PNG
    NEED_ALL = 7u,
};
/// The encodings `o` needs (0: raw only, nothing to encode).
unsigned encodings_needed(const proto::FrameOptions& o);

struct EdgeFrame {
    proto::FrameMeta meta;
    Plane<std::uint8_t> labels;
    Plane<float> confidence; // empty when the pipeline does not compute it
    ColorImage m1;
    std::uint64_t interval_ns = 0; // published_ns minus the previous frame's (set by StreamServer::publish)
    // Encodings, each made once per frame, off the network thread (the
    // publishing thread or the server's encoder thread; encode() below). A
    // thread claims a bit, writes the vector, then sets the bit in `ready`
    // (release); readers use a vector only after seeing its bit (acquire).
    // The pixels are immutable once published.
    std::vector<std::uint8_t> rle, png, m1_png;
    std::atomic<unsigned> ready{0};   // EncodingBit: the vector is complete
    std::atomic<unsigned> failed{0};  // EncodingBit: the encoder failed (the section goes out raw)
    std::atomic<unsigned> claimed{0}; // EncodingBit: a thread is making it (or made it)

    /// Before the frame is refilled (only its owner holds it).
    void reset_encodings() {
        ready.store(0);
        failed.store(0);
        claimed.store(0);
    }
    [[nodiscard]] bool has(unsigned bits) const { return (ready.load(std::memory_order_acquire) & bits) == bits; }
};

/// Makes the encodings in `bits` that nobody has claimed yet (any thread; the
/// frame must be published or owned). Returns the bits this call made.
unsigned encode(EdgeFrame& f, unsigned bits);

} // namespace rfcam::daemon
