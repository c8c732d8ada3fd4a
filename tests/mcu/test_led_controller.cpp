// SPDX-License-Identifier: MIT
// rfcamd's LedController against the firmware core (SimMcu) paced by the host clock: a timing
// stall longer than RFC_MAX_SKIP_EVENTS frames is accounted for (UNREPORTED), counted, and the
// frames it covers are never tagged; no camera frame is paired with the wrong light.
#include "mcu_test_util.hpp"

#include <led_controller.hpp>
#include <pairing.hpp>

#include <rfcam/camera/clock.hpp>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

using namespace rfcam;

namespace {

// The simulated MCU on the host clock (1 tick = 1 us since construction), driven from the
// reading thread like the virtual rig's wire. stall(): from a chosen tick on, neither the
// timing nor the main context runs until the stall ends; then everything due runs late.
struct PacedMcu {
    std::mutex mutex;
    mcu::SimMcu mcu{1'000'000};
    std::uint64_t t0_ns = camera::boottime_ns();
    std::uint64_t stall_from = 0, stall_until = 0; // ticks; 0: none
    std::vector<std::uint8_t> held;                // host bytes that arrived during the stall

    std::uint64_t host_ticks() const { return (camera::boottime_ns() - t0_ns) / 1000u; }
    bool stalled() const { return stall_until != 0 && mcu.now_ticks() >= stall_from; }
    // Brings the MCU to the host's time (mutex held).
    void sync() {
        const std::uint64_t t = host_ticks();
        if (stall_until != 0) {
            if (t < stall_from) {
                mcu.advance_to(t);
                return;
            }
            if (mcu.now_ticks() < stall_from) mcu.advance_to(stall_from);
            if (t < stall_until) return; // frozen
            mcu.stall_until(stall_until);
            stall_until = 0;
            if (!held.empty()) mcu.host_write(held);
            held.clear();
        }
        mcu.advance_to(t);
    }
};

class PacedTransport final : public mculink::Transport {
public:
    explicit PacedTransport(std::shared_ptr<PacedMcu> m) : m_(std::move(m)) {}
    int write(std::span<const std::uint8_t> bytes) override {
        std::lock_guard lock(m_->mutex);
        m_->sync();
        if (m_->stalled())
            m_->held.insert(m_->held.end(), bytes.begin(), bytes.end());
        else
            m_->mcu.host_write(bytes);
        return 0;
    }
    int read(std::span<std::uint8_t> buffer, int timeout_ms) override {
        const std::uint64_t end = now_ns() + static_cast<std::uint64_t>(timeout_ms) * 1'000'000u;
        for (;;) {
            if (pending_.empty()) {
                std::lock_guard lock(m_->mutex);
                m_->sync();
                if (!m_->stalled()) pending_ = m_->mcu.host_read();
            }
            if (!pending_.empty()) {
                const std::size_t n = std::min(buffer.size(), pending_.size());
                std::copy_n(pending_.begin(), n, buffer.begin());
                pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
                return static_cast<int>(n);
            }
            if (now_ns() >= end) return 0;
            std::this_thread::sleep_for(std::chrono::microseconds(300));
        }
    }
    int reopen() override { return 0; }
    std::uint64_t now_ns() const override { return camera::boottime_ns(); }

private:
    std::shared_ptr<PacedMcu> m_;
    std::vector<std::uint8_t> pending_;
};

template <class F> bool wait_for(F done, int timeout_ms) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    while (std::chrono::steady_clock::now() < end) {
        if (done()) return true;
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
    return done();
}

} // namespace

TEST_CASE("LedController: a stall of 20 frames is accounted for (8 skipped + 12 unreported), counted, never tagged") {
    auto paced = std::make_shared<PacedMcu>();
    daemon::LedSettings settings; // 2 s host timeout, 300 us flash delay, alternate select
    daemon::ReportBook book;
    daemon::Health health;
    const Rig rig = Rig::regular(8);
    daemon::LedController leds(std::make_unique<PacedTransport>(paced), settings, rig, book, health);
    const double fps = 100.0;
    const std::uint64_t period = 10'000; // ticks (us)
    REQUIRE_MESSAGE(leds.start(fps, 3000) == 0, leds.error());
    const auto patterns = leds.patterns();

    REQUIRE(wait_for([&] { return health.mcu_reports >= 5; }, 3000));
    // The stall: from 100 us before a frame slot s0 until 300 us after slot s0 + 20. Slots s0 ..
    // s0 + 19 are missed: the first 8 are reported SKIPPED | LATE, the other 12 as one range.
    std::uint64_t s0 = 0;
    {
        std::lock_guard lock(paced->mutex);
        paced->sync();
        s0 = paced->mcu.core().next_frame_ticks;
        if (s0 < paced->mcu.now_ticks() + 2000) s0 += period;
        paced->stall_from = s0 - 100;
        paced->stall_until = s0 + 20 * period + 300;
    }
    REQUIRE(wait_for([&] { return leds.frames_unreported() > 0; }, 3000));
    const std::uint64_t reports_after_stall = health.mcu_reports;
    REQUIRE(wait_for([&] { return health.mcu_reports >= reports_after_stall + 8; }, 3000));
    const mculink::LinkStats st = leds.link_stats();
    leds.stop();

    CHECK(leds.frames_unreported() == 12);
    CHECK(st.frames_unreported == 12);
    CHECK(st.frames_missing == 0); // every frame counter arrived: as a FLASH or inside the range
    CHECK(st.events_lost == 0);
    CHECK(health.mcu_events_lost == 0);
    CHECK(health.mcu_recoveries_total() == 0); // a stall is not a fault

    // The camera's view: one frame per trigger pulse, on the host clock. Which pattern really
    // lit each one comes from the recorded outputs (the truth the pairing must never contradict).
    struct Shot {
        std::uint64_t on = 0, off = 0;
        int slot = -1;
    };
    std::vector<Shot> shots;
    {
        std::lock_guard lock(paced->mutex);
        const auto& log = paced->mcu.log();
        for (std::size_t i = 1; i < log.size(); ++i) {
            if (!log[i - 1].trigger && log[i].trigger) shots.push_back({log[i].at_ticks, 0, -1});
            if (log[i - 1].trigger && !log[i].trigger && !shots.empty()) shots.back().off = log[i].at_ticks;
        }
        // Only whole pulses: the last one may be cut short by stop().
        std::erase_if(shots, [](const Shot& s) { return s.off - s.on != 3000u; });
        for (auto& s : shots) {
            const auto on = paced->mcu.lit_ticks_between(s.on, s.off);
            for (int slot = 0; slot < 2; ++slot) {
                bool match = true;
                for (unsigned c = 0; c < RFC_CHANNELS; ++c) {
                    const double ideal = patterns[static_cast<std::size_t>(slot)][c] * 2400.0 / 4095.0;
                    match = match && std::abs(static_cast<double>(on[c]) - ideal) <= 1.0;
                }
                if (match) s.slot = slot;
            }
        }
    }
    // No trigger (so no exposure, no light) during the stall's missed slots.
    std::size_t in_stall = 0;
    for (const auto& s : shots) in_stall += s.on >= s0 - 100 && s.on < s0 + 20 * period;
    CHECK(in_stall == 0);

    // 4 ms: under half the 10 ms period, so no frame can take a neighbour's report. The
    // fixture's MCU advances only when the reading thread runs, so on a loaded host its
    // reports can reach the host clock a few ms off (once seen: 8 frames dropped at 2 ms).
    daemon::FrameTagger tagger(4'000'000, 0);
    std::size_t tagged = 0, mispaired = 0, bad_flash = 0, mismatch = 0, other = 0, after_stall = 0;
    std::string other_reasons;
    for (std::size_t i = 0; i < shots.size(); ++i) {
        const auto& s = shots[i];
        const std::uint64_t ts = paced->t0_ns + s.on * 1000u;
        const auto r = tagger.tag(i, ts, book);
        const bool after = s.on > s0;
        after_stall += after;
        if (r.ok) {
            ++tagged;
            mispaired += r.report.slot != s.slot;
            CHECK(s.slot >= 0);
        } else if (after && r.reason == daemon::DropReason::BadFlash) {
            ++bad_flash; // the late frame after the stall (LATE)
        } else if (after && r.reason == daemon::DropReason::CounterMismatch) {
            ++mismatch; // the counter jumped by the 20 missed frames, the sensor saw no trigger
        } else {
            ++other;
            other_reasons.append(" ").append(std::to_string(i)).append(":").append(daemon::drop_reason_name(r.reason));
        }
    }
    MESSAGE("shots " << shots.size() << ", tagged " << tagged << ", after the stall " << after_stall
                     << ", dropped: bad_flash " << bad_flash << ", counter_mismatch " << mismatch
                     << ", other " << other << other_reasons);
    CHECK(mispaired == 0);
    CHECK(bad_flash == 1);
    CHECK(mismatch == 1);
    CHECK(other == 0);
    CHECK(tagged + 2 == shots.size());
    CHECK(after_stall >= 6);
}
