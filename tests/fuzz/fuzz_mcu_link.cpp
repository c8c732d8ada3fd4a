// SPDX-License-Identifier: MIT
// The host link's reply and event parser: the input is everything "the MCU"
// sends, cut into reads; the host runs identify, ping, get_status and drains
// events meanwhile, on a virtual clock (timeouts pass at once). Properties:
// every command ends in 0 or a documented error, events carry known types,
// and no more frames are counted than bytes arrived.
#include "fuzz_check.hpp"
#include "mcu_link.hpp"
#include "transport.hpp"

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <memory>

namespace {

using namespace rfcam::mculink;

class FuzzTransport final : public Transport {
public:
    FuzzTransport(const std::uint8_t* d, std::size_t n) : d_(d), n_(n) {}
    int write(std::span<const std::uint8_t>) override { return 0; }
    int read(std::span<std::uint8_t> buf, int timeout_ms) override {
        if (pos_ >= n_) {
            t_ += static_cast<std::uint64_t>(std::max(timeout_ms, 0)) * 1'000'000u + 1000u;
            return 0;
        }
        // Reads of 1..16 bytes, their size from the stream position.
        const std::size_t k = std::min({buf.size(), n_ - pos_, 1 + (pos_ * 7) % 16});
        std::copy_n(d_ + pos_, k, buf.data());
        pos_ += k;
        t_ += 1000u;
        return static_cast<int>(k);
    }
    int reopen() override { return 0; }
    std::uint64_t now_ns() const override { return t_; }
    [[nodiscard]] bool done() const { return pos_ >= n_; }

private:
    const std::uint8_t* d_;
    std::size_t n_, pos_ = 0;
    std::uint64_t t_ = 0;
};

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    if (size == 0) return 0;
    const std::uint8_t plan = data[0];
    auto owned = std::make_unique<FuzzTransport>(data + 1, size - 1);
    FuzzTransport* t = owned.get();
    McuLink::Options o;
    o.reply_timeout_ms = 5;
    o.retries = 1;
    o.auto_restore = false;
    o.max_queued_events = 64;
    McuLink link(std::move(owned), o);
    // Every command ends in 0 or one of the documented errors.
    auto documented = [](int r) {
        return r == 0 || r == -ETIMEDOUT || r == -EPROTO || r == -EINVAL || r == -EBUSY || r == -EPERM ||
               r == -EAGAIN || r == -EIO;
    };
    for (int step = 0; step < 64 && !t->done(); ++step) {
        switch ((plan >> (2 * (step % 4))) & 3) {
        case 0: FUZZ_CHECK(documented(link.identify())); break;
        case 1: FUZZ_CHECK(documented(link.ping())); break;
        case 2: {
            Status s;
            FUZZ_CHECK(documented(link.get_status(&s)));
            break;
        }
        default: break;
        }
        while (auto e = link.next_event(0)) {
            FUZZ_CHECK(e->type == Event::Type::Boot || e->type == Event::Type::Flash || e->type == Event::Type::Fault ||
                       e->type == Event::Type::Unreported);
        }
    }
    const LinkStats& st = link.stats();
    FUZZ_CHECK(st.frames_ok <= size);
    return 0;
}
