// SPDX-License-Identifier: MIT
// Transport to an in-process simulated MCU (mcu/host SimMcu) on its virtual clock.
#include "sim_transport.hpp"

#include <algorithm>

namespace rfcam::mculink {

int SimTransport::write(std::span<const uint8_t> bytes) {
    std::vector<uint8_t> b(bytes.begin(), bytes.end());
    if (to_mcu_) to_mcu_(b);
    mcu_.host_write(b);
    return 0;
}

int SimTransport::read(std::span<uint8_t> buffer, int timeout_ms) {
    const uint64_t end = mcu_.now_ticks() + mcu_.us_to_ticks(static_cast<uint64_t>(timeout_ms) * 1000u);
    for (;;) {
        if (pending_.empty()) {
            std::vector<uint8_t> got = mcu_.host_read();
            if (to_host_ && !got.empty()) to_host_(got);
            pending_ = std::move(got);
        }
        if (!pending_.empty()) {
            size_t n = std::min(buffer.size(), pending_.size());
            std::copy_n(pending_.begin(), n, buffer.begin());
            pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
            return static_cast<int>(n);
        }
        if (mcu_.now_ticks() >= end) return 0;
        mcu_.advance_to(std::min(end, mcu_.now_ticks() + mcu_.us_to_ticks(step_us_)));
    }
}

uint64_t SimTransport::now_ns() const {
    return mcu_.now_ticks() * 1'000'000'000u / mcu_.tick_hz();
}

} // namespace rfcam::mculink
