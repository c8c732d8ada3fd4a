// SPDX-License-Identifier: MIT
// The LED controller: MCU configuration from the rig file, flash events as host-time reports.
#include "led_controller.hpp"

#include "log.hpp"
#include "rfcam/camera/clock.hpp"
#include "rfcam/rig/patterns.hpp"

#include <pthread.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>

namespace rfcam::daemon {

namespace {
constexpr std::uint32_t kFlashWindowMaxUs = 20000; // SET_TIMING's range (docs/mcu-protocol.md)
// Recovery (docs/daemon.md, "Recovery").
constexpr std::uint64_t kBackoffMinNs = 100'000'000ull;   // first retry after a failed re-arm
constexpr std::uint64_t kBackoffMaxNs = 5'000'000'000ull;  // the backoff doubles up to this
constexpr std::uint64_t kQuietNs = 10'000'000'000ull;      // trouble this long after a recovery: at once again
constexpr std::uint64_t kCheckNs = 1'000'000'000ull;       // GET_STATUS check of the MCU's mode and fault
} // namespace

const char* recovery_cause_name(RecoveryCause c) {
    switch (c) {
    case RecoveryCause::HostSilence: return "host_silence";
    case RecoveryCause::McuReset: return "mcu_reset";
    case RecoveryCause::LinkError: return "link_error";
    case RecoveryCause::Other:
    case RecoveryCause::Count: break;
    }
    return "other";
}

const char* mcu_fault_name(int fault) {
    switch (fault) {
    case RFC_FAULT_NONE: return "none";
    case RFC_FAULT_HOST_SILENT: return "host_silence";
    case RFC_FAULT_PATTERN_INVALID: return "pattern_invalid";
    default: return "other";
    }
}

LedController::LedController(std::unique_ptr<mculink::Transport> transport, const LedSettings& settings,
                             const Rig& rig, ReportBook& book, Health& health)
    : link_(std::make_unique<mculink::McuLink>(std::move(transport))), settings_(settings), rig_(rig), book_(book),
      health_(health) {}

LedController::~LedController() { stop(); }

int LedController::fail(int err, const std::string& what) {
    error_ = "mcu: " + what + (link_->error().empty() ? "" : " (" + link_->error() + ")");
    return err;
}

mculink::Duties LedController::duties(const std::vector<float>& duty) {
    mculink::Duties d{};
    for (std::size_t c = 0; c < duty.size() && c < d.size(); ++c)
        d[c] = static_cast<std::uint16_t>(std::lround(std::clamp(duty[c], 0.0f, 1.0f) * RFC_DUTY_MAX));
    return d;
}

int LedController::sync_clock() {
    // The sample with the shortest round trip bounds the error by half of it.
    std::uint64_t best_rtt = UINT64_MAX;
    for (int i = 0; i < 8; ++i) {
        mculink::Status st;
        const std::uint64_t t0 = camera::boottime_ns();
        if (int r = link_->get_status(&st); r < 0) return r;
        const std::uint64_t t1 = camera::boottime_ns();
        if (t1 - t0 < best_rtt) {
            best_rtt = t1 - t0;
            const double tick_ns = static_cast<double>(st.now_ticks) * 1e9 / tick_hz_;
            offset_ns_ = static_cast<std::int64_t>((t0 + t1) / 2) - static_cast<std::int64_t>(tick_ns);
        }
    }
    RFCAM_LOG(Mcu, Debug) << "clock map: offset " << offset_ns_ << " ns, best round trip " << best_rtt << " ns";
    return 0;
}

int LedController::start(double fps, std::uint32_t exposure_us, gpio::GpioChip* select_chip, int select_line) {
    select_chip_ = select_chip;
    select_line_ = select_line;
    mculink::Identity id;
    if (int r = link_->identify(&id); r < 0) return fail(r, "identify failed");
    tick_hz_ = id.tick_hz ? id.tick_hz : 1;
    identity_ = id.board + " fw " + std::to_string(id.fw_major) + "." + std::to_string(id.fw_minor) + "." +
                std::to_string(id.fw_patch) + " proto " + std::to_string(id.proto_version);
    if (rig_.size() * 3 > id.channels)
        return fail(-EINVAL, "the rig has " + std::to_string(rig_.size()) + " LEDs, the MCU drives " +
                                 std::to_string(id.channels / 3));
    frame_period_us_ = static_cast<std::uint32_t>(std::lround(1e6 / fps));
    start_exposure_us_ = exposure_us;
    const mculink::Timing t = timing_for(exposure_us);
    if (int r = link_->set_safety(settings_.host_timeout_ms); r < 0) return fail(r, "set_safety refused");
    if (int r = link_->set_timing(t); r < 0)
        return fail(r, "timing refused (period " + std::to_string(t.frame_period_us) + " us, exposure " +
                           std::to_string(t.exposure_us) + " us, window " + std::to_string(t.flash_window_us) + " us)");
    if (!patterns_) patterns_ = std::array<mculink::Duties, 2>{duties(sim::duty_m1(rig_)), duties(sim::duty_m2(rig_))};
    if (int r = link_->set_pattern(0, (*patterns_)[0]); r < 0) return fail(r, "pattern H refused");
    if (int r = link_->set_pattern(1, (*patterns_)[1]); r < 0) return fail(r, "pattern H-bar refused");
    if (int r = sync_clock(); r < 0) return fail(r, "clock sync failed");
    const auto select = settings_.select == "gpio" ? mculink::SelectMode::Gpio : mculink::SelectMode::Alternate;
    if (select_chip_ && select_line_ >= 0) select_chip_->set_value(static_cast<unsigned>(select_line_), false);
    if (int r = link_->set_mode(mculink::TriggerMode::Master, select, 0); r < 0) return fail(r, "set_mode refused");
    exposure_us_ = exposure_us;
    health_.mcu_state = 1;
    health_.mcu_fault = 0;
    health_.mcu_armed = true;
    RFCAM_LOG(Mcu, Info) << "LED controller " << identity_ << ": master mode, " << t.frame_period_us << " us period, "
                         << t.exposure_us << " us exposure, " << t.flash_window_us << " us flash window";
    stop_ = false;
    running_ = true;
    thread_ = std::thread([this] { loop(); });
    return 0;
}

mculink::Timing LedController::timing_for(std::uint32_t exposure_us) const {
    mculink::Timing t;
    t.frame_period_us = frame_period_us_;
    t.exposure_us = exposure_us;
    t.flash_delay_us = settings_.flash_delay_us;
    const std::uint32_t d = settings_.flash_delay_us, e0 = start_exposure_us_;
    const std::uint32_t w0 = settings_.flash_window_us ? settings_.flash_window_us : (e0 > 2 * d ? e0 - 2 * d : 1);
    if (exposure_us == e0) {
        t.flash_window_us = w0;
    } else {
        // Another exposure (calibration): the window keeps its share of the
        // exposure, so the on-time per duty scales with the exposure as the
        // routine assumes, within what SET_TIMING takes (delay + window <=
        // exposure, window <= 20 ms).
        double w = static_cast<double>(w0) * exposure_us / std::max<std::uint32_t>(1, e0);
        w = std::min({w, static_cast<double>(exposure_us > d ? exposure_us - d : 1), static_cast<double>(kFlashWindowMaxUs)});
        t.flash_window_us = static_cast<std::uint32_t>(std::max(1.0, std::floor(w)));
    }
    t.pwm_period_us = std::min<std::uint32_t>(1000, t.flash_window_us);
    return t;
}

void LedController::set_initial_patterns(const mculink::Duties& h, const mculink::Duties& hbar) {
    patterns_ = std::array<mculink::Duties, 2>{h, hbar};
}

namespace {
// Takes the link from the controller's loop (which yields between turns).
class LinkTurn {
public:
    LinkTurn(std::mutex& m, std::atomic<int>& waiters) : waiters_(waiters) {
        ++waiters_;
        lock_ = std::unique_lock(m);
        --waiters_;
    }

private:
    std::atomic<int>& waiters_;
    std::unique_lock<std::mutex> lock_;
};
} // namespace

int LedController::upload_patterns(const mculink::Duties& h, const mculink::Duties& hbar) {
    LinkTurn turn(link_mutex_, link_waiters_);
    if (int r = link_->set_pattern(0, h); r < 0) return r;
    if (int r = link_->set_pattern(1, hbar); r < 0) return r;
    patterns_ = std::array<mculink::Duties, 2>{h, hbar};
    return 0;
}

int LedController::light_test(const mculink::Duties& duty) {
    LinkTurn turn(link_mutex_, link_waiters_);
    if (int r = link_->set_pattern(0, duty); r < 0) return r;
    return link_->set_pattern(1, duty);
}

int LedController::set_exposure(std::uint32_t exposure_us, std::string& why) {
    LinkTurn turn(link_mutex_, link_waiters_);
    const std::uint32_t old = exposure_us_.load();
    if (exposure_us == old) return 0;
    const auto select = settings_.select == "gpio" ? mculink::SelectMode::Gpio : mculink::SelectMode::Alternate;
    const mculink::Timing t = timing_for(exposure_us);
    if (int r = link_->stop(); r < 0) {
        why = "STOP failed (" + link_->error() + ")";
        return r;
    }
    int r = link_->set_timing(t);
    if (r < 0) {
        static constexpr const char* kField[] = {"frame period", "exposure", "flash delay", "flash window", "PWM period"};
        const mculink::Refusal& f = link_->refusal();
        why = "SET_TIMING refused exposure " + std::to_string(exposure_us) + " us (frame period " +
              std::to_string(t.frame_period_us) + " us, flash window " + std::to_string(t.flash_window_us) + " us" +
              (f.status == RFC_E_RANGE && f.detail < 5 ? std::string(": ") + kField[f.detail] + " out of range" : std::string()) +
              "; the exposure must be at most the period - 100 us)";
        link_->set_timing(timing_for(old)); // back to the running timing
    }
    if (int m = link_->set_mode(mculink::TriggerMode::Master, select, 0); m < 0) {
        why += (why.empty() ? "" : "; ") + std::string("SET_MODE failed (") + link_->error() + "): LEDs and trigger idle";
        return m;
    }
    if (r < 0) return r;
    exposure_us_ = exposure_us;
    RFCAM_LOG(Mcu, Info) << "exposure " << exposure_us << " us, flash window " << t.flash_window_us << " us";
    return 0;
}

int LedController::restore_patterns() {
    LinkTurn turn(link_mutex_, link_waiters_);
    if (!patterns_) return -EINVAL;
    if (int r = link_->set_pattern(0, (*patterns_)[0]); r < 0) return r;
    return link_->set_pattern(1, (*patterns_)[1]);
}

std::array<mculink::Duties, 2> LedController::patterns() {
    LinkTurn turn(link_mutex_, link_waiters_);
    return patterns_.value_or(std::array<mculink::Duties, 2>{});
}

int LedController::status(mculink::Status& out) {
    LinkTurn turn(link_mutex_, link_waiters_);
    return link_->get_status(&out);
}

mculink::LinkStats LedController::link_stats() {
    LinkTurn turn(link_mutex_, link_waiters_);
    return link_->stats();
}

void LedController::stop() {
    if (!running_) return;
    stop_ = true;
    thread_.join();
    running_ = false;
    std::lock_guard lock(link_mutex_);
    link_->stop(); // LEDs off, trigger idle
    health_.mcu_state = 0;
    health_.mcu_armed = false;
}

void LedController::request_recovery(RecoveryCause cause, std::uint64_t now) {
    health_.mcu_armed = false;
    if (recovery_pending_) return; // one chain of attempts at a time, named by its first cause
    recovery_pending_ = true;
    recovery_cause_ = cause;
    if (last_recovery_ns_ == 0 || now - last_recovery_ns_ > kQuietNs) {
        recovery_backoff_ns_ = kBackoffMinNs;
        recovery_due_ns_ = now;
    } else {
        // Trouble again soon after a recovery: wait, and longer each time.
        recovery_due_ns_ = now + recovery_backoff_ns_;
        recovery_backoff_ns_ = std::min(2 * recovery_backoff_ns_, kBackoffMaxNs);
    }
}

int LedController::rearm(bool& changed) {
    changed = false;
    mculink::Status st;
    int r = recovery_cause_ == RecoveryCause::LinkError ? -ETIMEDOUT : link_->get_status(&st);
    if (r == -ETIMEDOUT || r == -EIO) {
        health_.mcu_state = 2;
        changed = true;
        r = link_->reconnect(); // identify and restore; a latched fault refuses its SET_MODE (-EPERM): cleared below
        if (r < 0 && r != -EPERM) return r;
        r = link_->get_status(&st);
    }
    if (r < 0) return r;
    health_.mcu_state = 1;
    health_.mcu_fault = st.fault;
    armed_at_ticks_ = st.now_ticks;
    if (st.fault == RFC_FAULT_NONE && st.trigger_mode == RFC_TRIG_MASTER) return 0; // e.g. restored after a reset
    changed = true;
    if (st.fault != RFC_FAULT_NONE)
        if (r = link_->clear_fault(); r < 0) return r;
    if (r = link_->restore(); r < 0) return r; // safety, timing, patterns as last sent, then the mode
    if (r = link_->get_status(&st); r < 0) return r;
    if (st.trigger_mode != RFC_TRIG_MASTER) {
        const auto select = settings_.select == "gpio" ? mculink::SelectMode::Gpio : mculink::SelectMode::Alternate;
        if (r = link_->set_mode(mculink::TriggerMode::Master, select, 0); r < 0) return r;
        if (r = link_->get_status(&st); r < 0) return r;
    }
    health_.mcu_fault = st.fault;
    armed_at_ticks_ = st.now_ticks;
    return st.fault == RFC_FAULT_NONE && st.trigger_mode == RFC_TRIG_MASTER ? 0 : -EAGAIN;
}

void LedController::check_armed(std::uint64_t now) {
    mculink::Status st;
    if (link_->get_status(&st) < 0) return; // an unanswered link: the ping finds it
    health_.mcu_fault = st.fault;
    if (st.fault != RFC_FAULT_NONE && !recovery_pending_) {
        RFCAM_LOG(Mcu, Error) << "MCU fault " << int(st.fault) << " (" << mcu_fault_name(st.fault)
                              << ") latched (GET_STATUS), LEDs off: re-arming";
    } else if (st.trigger_mode != RFC_TRIG_MASTER && !recovery_pending_) {
        RFCAM_LOG(Mcu, Error) << "MCU not in master mode (GET_STATUS: mode " << int(st.trigger_mode) << "): re-arming";
    }
    if (st.fault != RFC_FAULT_NONE)
        request_recovery(st.fault == RFC_FAULT_HOST_SILENT ? RecoveryCause::HostSilence : RecoveryCause::Other, now);
    else if (st.trigger_mode != RFC_TRIG_MASTER)
        request_recovery(RecoveryCause::Other, now); // idle without a FAULT event we saw (lost, or a failed command)
    else if (!recovery_pending_)
        health_.mcu_armed = true;
}

void LedController::loop() {
    pthread_setname_np(pthread_self(), "rfcamd-led"); // for top -H, perf and gdb
    std::uint64_t last_ping = camera::boottime_ns();
    std::uint64_t last_sync = last_ping, last_check = last_ping, last_turn = last_ping;
    const std::uint64_t ping_ns = static_cast<std::uint64_t>(settings_.host_timeout_ms) * 1'000'000u / 4;
    while (!stop_) {
        if (link_waiters_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1)); // let a waiter take the link
        std::lock_guard turn(link_mutex_);
        auto ev = link_->next_event(20);
        const std::uint64_t now = camera::boottime_ns();
        // A turn this late after the previous one ended: the daemon itself stalled (stopped,
        // starved) or a console command held the link; the MCU may have given up on us.
        const std::uint64_t gap = now - last_turn;
        if (gap > ping_ns) {
            if (gap > static_cast<std::uint64_t>(settings_.host_timeout_ms) * 1'000'000u) {
                RFCAM_LOG(Mcu, Warn) << "LED controller loop stalled " << gap / 1'000'000
                                     << " ms (longer than the MCU's host timeout): checking the MCU";
            }
            last_check = 0; // check now
        }
        if (ev) {
            if (ev->type == mculink::Event::Type::Flash) {
                FlashReport r;
                r.frame_counter = ev->frame_counter;
                r.slot = ev->slot;
                r.full = (ev->flags & (RFC_FLASH_SKIPPED | RFC_FLASH_LATE | RFC_FLASH_CLIPPED)) == 0;
                r.exposure_start_ns = static_cast<std::uint64_t>(
                    offset_ns_ + static_cast<std::int64_t>(static_cast<double>(ev->exposure_start_ticks) * 1e9 / tick_hz_));
                r.mcu_epoch = epoch_;
                book_.add(r);
                ++health_.mcu_reports;
                if (select_chip_ && select_line_ >= 0)
                    select_chip_->set_value(static_cast<unsigned>(select_line_), r.slot == 0);
            } else if (ev->type == mculink::Event::Type::Unreported) {
                // A timing stall longer than RFC_MAX_SKIP_EVENTS frames: these frames had no
                // trigger and no light. No report is added for them, so no camera frame can be
                // tagged with one; the tagger's counter check drops the first frame after the
                // jump (the sensor saw no trigger for them) and re-anchors.
                frames_unreported_ += ev->frames_unreported;
                RFCAM_LOG(Mcu, Warn) << "MCU frames " << ev->frame_counter << ".."
                                     << ev->frame_counter + (ev->frames_unreported - 1u)
                                     << " not reported (timing stall): no trigger, no light, counted lost";
            } else if (ev->type == mculink::Event::Type::Boot && health_.mcu_reports > 0) {
                // The link restores configuration and mode by itself; counters restart.
                // The recovery below checks that the MCU runs again (and re-arms it if not).
                ++epoch_;
                ++health_.mcu_resets;
                armed_at_ticks_ = 0; // a new boot: its ticks start again
                RFCAM_LOG(Mcu, Warn) << "MCU reset (cause " << int(ev->reset_cause) << "): configuration restored";
                sync_clock();
                last_sync = camera::boottime_ns();
                request_recovery(RecoveryCause::McuReset, now);
            } else if (ev->type == mculink::Event::Type::Fault && ev->at_ticks < armed_at_ticks_) {
                // Queued before a re-arm that already cleared it (a GET_STATUS check found it first).
                RFCAM_LOG(Mcu, Info) << "MCU fault " << int(ev->fault) << " (" << mcu_fault_name(ev->fault)
                                     << ") detail " << ev->detail << ": already re-armed";
            } else if (ev->type == mculink::Event::Type::Fault) {
                health_.mcu_fault = ev->fault;
                RFCAM_LOG(Mcu, Error) << "MCU fault " << int(ev->fault) << " (" << mcu_fault_name(ev->fault) << ") detail "
                                      << ev->detail << (ev->leds_off ? ", LEDs off" : "") << ": re-arming";
                request_recovery(ev->fault == RFC_FAULT_HOST_SILENT ? RecoveryCause::HostSilence : RecoveryCause::Other,
                                 now);
            }
            if (ev->events_lost_before) health_.mcu_events_lost += ev->events_lost_before;
        }
        if (!recovery_pending_ && now - last_ping > ping_ns) {
            last_ping = now;
            if (link_->ping() < 0) {
                health_.mcu_state = 2;
                RFCAM_LOG(Mcu, Warn) << "link silent: reconnecting (" << link_->error() << ")";
                request_recovery(RecoveryCause::LinkError, now);
            } else {
                health_.mcu_state = 1;
            }
        }
        if (!recovery_pending_ && now - last_check > kCheckNs) {
            last_check = now;
            check_armed(now);
        }
        if (recovery_pending_ && now >= recovery_due_ns_) {
            bool changed = false;
            const int r = rearm(changed);
            const std::uint64_t done = camera::boottime_ns();
            last_ping = last_check = done;
            if (r == 0) {
                recovery_pending_ = false;
                last_recovery_ns_ = done;
                if (changed) ++epoch_; // a new segment: the tagger does not compare counters across it
                sync_clock();
                last_sync = camera::boottime_ns();
                health_.mcu_state = 1;
                health_.mcu_fault = 0;
                health_.mcu_armed = true;
                health_.count_recovery(recovery_cause_);
                RFCAM_LOG(Mcu, Warn) << "MCU re-armed after " << recovery_cause_name(recovery_cause_) << " ("
                                     << (changed ? "configuration and master mode sent again" : "already running")
                                     << ", " << (done - now) / 1'000'000 << " ms)";
            } else {
                ++health_.mcu_recovery_failures;
                recovery_due_ns_ = done + recovery_backoff_ns_;
                RFCAM_LOG(Mcu, Warn) << "MCU re-arm after " << recovery_cause_name(recovery_cause_) << " failed ("
                                     << std::strerror(-r) << (link_->error().empty() ? "" : ", " + link_->error())
                                     << "): next try in " << recovery_backoff_ns_ / 1'000'000 << " ms";
                recovery_backoff_ns_ = std::min(2 * recovery_backoff_ns_, kBackoffMaxNs);
            }
        }
        if (now - last_sync > 5'000'000'000ull) {
            last_sync = now;
            sync_clock();
        }
        last_turn = camera::boottime_ns();
    }
}

} // namespace rfcam::daemon
