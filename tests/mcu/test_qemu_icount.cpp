// SPDX-License-Identifier: MIT
// The real STM32F405 ELF under qemu-system-arm -icount (instruction-counted, deterministic
// guest time), USART1 on a TCP socket with nodelay: at the shortest periods the firmware allows
// (1 ms frames in MASTER, 100 us PWM in CONTINUOUS) its main loop still answers every PING
// within the host's timeout, every frame sits exactly on its grid with no LATE edge, and the
// host-silence fault comes exactly host_timeout_ms after the last command.
//
// RFCAM_MCU_ELF=path runs another firmware build (e.g. an older one, to see the faults).
#define DOCTEST_CONFIG_IMPLEMENT
#include "qemu_firmware.hpp"
#include "mcu_test_util.hpp"

#include <core/rfc_core.h>
#include <doctest/doctest.h>

#include <algorithm>
#include <cmath>
#include <arpa/inet.h>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <string>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

using namespace rfcam;
using mculink::Event;
using Clock = std::chrono::steady_clock;

namespace {

// One instruction = 2^3 ns of guest time: 125 MIPS, below the 168 MHz Cortex-M4 it stands for,
// so the main loop's share measured here is a lower bound for silicon's.
constexpr const char* kIcount = "shift=3";

// The test listens; QEMU connects its first serial port (USART1) to it with TCP_NODELAY.
class Qemu {
public:
    Qemu() {
        listen_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
        REQUIRE(listen_ >= 0);
        sockaddr_in a{};
        a.sin_family = AF_INET;
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        REQUIRE(::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0);
        socklen_t len = sizeof a;
        REQUIRE(::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &len) == 0);
        REQUIRE(::listen(listen_, 1) == 0);
        const std::string serial =
            "tcp:127.0.0.1:" + std::to_string(ntohs(a.sin_port)) + ",server=off,nodelay=on";
        char log_name[] = "/tmp/rfcam-qemu-icount-XXXXXX";
        int log = ::mkstemp(log_name);
        REQUIRE(log >= 0);
        log_path_ = log_name;
        const std::string qemu = RFCAM_QEMU_SYSTEM_ARM, elf = mcutest::elf_path();
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            ::dup2(log, 1);
            ::dup2(log, 2);
            int devnull = ::open("/dev/null", O_RDONLY);
            if (devnull >= 0) ::dup2(devnull, 0);
            ::execl(qemu.c_str(), qemu.c_str(), "-M", "netduinoplus2", "-nographic", "-monitor", "none",
                    "-icount", kIcount, "-serial", serial.c_str(), "-kernel", elf.c_str(),
                    static_cast<char*>(nullptr));
            ::_exit(127);
        }
        ::close(log);
        pollfd p{listen_, POLLIN, 0};
        REQUIRE_MESSAGE(::poll(&p, 1, 10000) == 1, "qemu did not connect: " << output());
        fd_ = ::accept4(listen_, nullptr, nullptr, SOCK_CLOEXEC);
        REQUIRE(fd_ >= 0);
        int one = 1;
        ::setsockopt(fd_, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    }
    ~Qemu() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (fd_ >= 0) ::close(fd_);
        if (listen_ >= 0) ::close(listen_);
        if (!log_path_.empty()) ::unlink(log_path_.c_str());
    }
    int take_fd() {
        int f = fd_;
        fd_ = -1;
        return f;
    }
    std::string output() const {
        std::string s;
        if (FILE* f = std::fopen(log_path_.c_str(), "r")) {
            char b[256];
            size_t n;
            while ((n = std::fread(b, 1, sizeof b, f)) > 0) s.append(b, n);
            std::fclose(f);
        }
        return s;
    }

private:
    pid_t pid_ = -1;
    int listen_ = -1, fd_ = -1;
    std::string log_path_;
};

class TcpTransport final : public mculink::Transport {
public:
    explicit TcpTransport(int fd) : fd_(fd) {}
    ~TcpTransport() override { ::close(fd_); }
    int write(std::span<const uint8_t> b) override {
        size_t off = 0;
        while (off < b.size()) {
            ssize_t n = ::send(fd_, b.data() + off, b.size() - off, MSG_NOSIGNAL);
            if (n < 0 && errno == EINTR) continue;
            if (n <= 0) return -EIO;
            off += static_cast<size_t>(n);
        }
        return 0;
    }
    int read(std::span<uint8_t> buf, int timeout_ms) override {
        pollfd p{fd_, POLLIN, 0};
        int r = ::poll(&p, 1, timeout_ms);
        if (r < 0) return errno == EINTR ? 0 : -EIO;
        if (r == 0) return 0;
        ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
        if (n < 0) return errno == EINTR || errno == EAGAIN ? 0 : -EIO;
        if (n == 0) return -EIO; // qemu went away
        return static_cast<int>(n);
    }
    int reopen() override { return 0; }
    uint64_t now_ns() const override {
        return static_cast<uint64_t>(
            std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now().time_since_epoch()).count());
    }

private:
    int fd_;
};

struct Rtt {
    std::vector<double> ms;
    // Wall time per unit of the MCU's time over the pings (at least 1): how much slower than
    // real time the host emulated the guest meanwhile.
    double slowdown = 1.0;
    void add(double v) { ms.push_back(v); }
    double pct(double q) {
        std::sort(ms.begin(), ms.end());
        return ms.empty() ? 0 : ms[std::min(ms.size() - 1, static_cast<size_t>(q * static_cast<double>(ms.size())))];
    }
};

// "Answered within the host's timeout": every PING got its ACK (ping_for requires it) and
// nearly all on the first try, within McuLink's default 100 ms. The round trip is wall-clock
// time through the emulator and this process, so a loaded host may push a rare one past
// 100 ms (one retransmission); a starved main loop answers none. The typical round trip is
// bounded in the MCU's time: 20 ms of it, however much slower than real time the host runs it.
void check_answered(Rtt& rtt, uint32_t retransmits) {
    CHECK(retransmits * 50u <= rtt.ms.size()); // at most 2 % needed a second try
    CHECK_MESSAGE(rtt.pct(0.5) < 20.0 * rtt.slowdown, "emulated " << rtt.slowdown << "x slower than real time");
    CHECK(rtt.pct(0.9) < 100.0);
}

struct Session {
    Qemu qemu;
    mculink::McuLink link;
    mculink::Identity id;
    Session() : link(std::make_unique<TcpTransport>(qemu.take_fd())) { // the host's defaults: 100 ms, 5 retries
        REQUIRE_MESSAGE(link.identify(&id) == 0, link.error() << "; qemu: " << qemu.output());
        REQUIRE(id.board == "stm32f405");
        REQUIRE((id.board_flags & RFC_BOARD_EMULATED) != 0);
        REQUIRE(id.tick_hz == 100'000'000u);
        MESSAGE("identify: " << link.stats().retransmits << " retransmits (the guest was still booting)");
    }
    uint64_t us(uint64_t v) const { return v * id.tick_hz / 1'000'000u; }

    // A 2 s host-silence safety, the timing, pattern 0 (and pattern 1 when given)
    // and the mode: the MCU running, as each case needs.
    void start(const mculink::Timing& t, const mculink::Duties& h, const mculink::Duties* hbar,
               mculink::TriggerMode trigger, mculink::SelectMode select) {
        REQUIRE(link.set_safety(2000) == 0);
        REQUIRE(link.set_timing(t) == 0);
        REQUIRE(link.set_pattern(0, h) == 0);
        if (hbar) REQUIRE(link.set_pattern(1, *hbar) == 0);
        REQUIRE(link.set_mode(trigger, select, 0) == 0);
    }

    // Pings back to back (about 2 ms apart) until mcu_ms of the MCU's time have passed; every
    // one must be answered on its first try (retransmits counts the misses). Events meanwhile
    // go to `events`. Guest time under -icount runs at whatever rate the host emulates, so the
    // span is measured on the MCU's clock, with a generous wall-clock bound.
    Rtt ping_for(uint32_t mcu_ms, std::vector<Event>& events, uint32_t& retransmits) {
        Rtt rtt;
        const uint32_t retx0 = link.stats().retransmits;
        mculink::Status st;
        REQUIRE(link.get_status(&st) == 0);
        const uint64_t start_ticks = st.now_ticks, end_ticks = st.now_ticks + us(uint64_t{mcu_ms} * 1000u);
        const auto start = Clock::now();
        for (unsigned n = 1;; ++n) {
            const auto t0 = Clock::now();
            const int r = link.ping();
            rtt.add(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
            REQUIRE_MESSAGE(r == 0, link.error());
            while (auto e = link.next_event(0)) events.push_back(*e);
            if (auto e = link.next_event(2)) events.push_back(*e);
            if (n % 16 == 0) {
                REQUIRE(link.get_status(&st) == 0);
                if (st.now_ticks >= end_ticks) break;
                REQUIRE_MESSAGE(std::chrono::duration<double>(Clock::now() - start).count() < 30.0,
                                "the emulation is too slow: " << (end_ticks - st.now_ticks) << " ticks short");
            }
        }
        while (auto e = link.next_event(0)) events.push_back(*e);
        retransmits = link.stats().retransmits - retx0;
        const double wall_s = std::chrono::duration<double>(Clock::now() - start).count();
        const double mcu_s = static_cast<double>(st.now_ticks - start_ticks) / static_cast<double>(id.tick_hz);
        rtt.slowdown = std::max(1.0, wall_s / mcu_s);
        MESSAGE(mcu_ms << " ms of MCU time in " << wall_s << " s wall (" << rtt.slowdown << "x real time)");
        return rtt;
    }

    // GET_STATUS as the last command (its now_ticks is when the MCU heard it), then silence:
    // returns the FAULT's at_ticks minus that.
    int64_t silence(uint32_t timeout_ms, std::vector<Event>& after) {
        REQUIRE(link.set_safety(timeout_ms) == 0);
        mculink::Status st;
        REQUIRE(link.get_status(&st) == 0);
        const auto start = Clock::now();
        std::optional<Event> fault;
        while (!fault && std::chrono::duration<double>(Clock::now() - start).count() < 10.0) {
            auto e = link.next_event(20);
            if (!e) continue;
            if (e->type == Event::Type::Fault)
                fault = e;
            else
                after.push_back(*e);
        }
        REQUIRE(fault.has_value());
        CHECK(fault->fault == RFC_FAULT_HOST_SILENT);
        CHECK(fault->leds_off);
        CHECK(fault->detail == timeout_ms);
        return static_cast<int64_t>(fault->at_ticks - st.now_ticks);
    }
};

} // namespace

TEST_CASE("QEMU -icount, MASTER at 1 ms: PING answered in time, exact period, no LATE, exact host-silence fault") {
    Session s;
    mculink::Timing t;
    t.frame_period_us = RFC_FRAME_PERIOD_MIN_US; // 1000
    t.exposure_us = 800;
    t.flash_delay_us = 100;
    t.flash_window_us = 500;
    t.pwm_period_us = RFC_PWM_PERIOD_MIN_US;
    const mculink::Duties hbar = mcutest::pattern_hbar();
    s.start(t, mcutest::pattern_h(), &hbar, mculink::TriggerMode::Master, mculink::SelectMode::Alternate);

    std::vector<Event> ev;
    uint32_t retx = 0;
    Rtt rtt = s.ping_for(400, ev, retx);
    const auto& ls = s.link.stats();
    MESSAGE("MASTER 1 ms: " << rtt.ms.size() << " pings, round trip p50 " << rtt.pct(0.5) << " ms, p99 "
                            << rtt.pct(0.99) << " ms, max " << rtt.pct(1.0) << " ms; retransmits "
                            << retx << ", timeouts " << ls.timeouts);
    check_answered(rtt, retx);

    std::vector<Event> flashes;
    for (const auto& e : ev)
        if (e.type == Event::Type::Flash) flashes.push_back(e);
    REQUIRE(flashes.size() >= 390); // 400 ms of 1 ms frames
    size_t late = 0, bad = 0, off_grid = 0, steps = 0;
    uint32_t late_max = 0;
    for (size_t i = 0; i < flashes.size(); ++i) {
        const auto& e = flashes[i];
        late += (e.flags & RFC_FLASH_LATE) != 0;
        bad += e.flags != 0 || e.flash_offset_ticks != s.us(100) || e.flash_lit_ticks != s.us(500);
        late_max = std::max(late_max, e.late_ticks);
        if (i == 0) continue;
        const auto& p = flashes[i - 1];
        ++steps;
        off_grid += e.frame_counter != p.frame_counter + 1 ||
                    e.exposure_start_ticks - p.exposure_start_ticks != s.us(1000);
    }
    const double span_ms = static_cast<double>(flashes.back().exposure_start_ticks - flashes.front().exposure_start_ticks) /
                           static_cast<double>(s.us(1000));
    MESSAGE("frames " << flashes.size() << " over " << span_ms << " periods; LATE " << late << ", not exact "
                      << bad << ", off the 1 ms grid " << off_grid << " of " << steps << ", late_ticks max "
                      << late_max << " (" << static_cast<double>(late_max) * 1e3 / static_cast<double>(s.us(1000)) << " us); events lost "
                      << ls.events_lost << ", frames missing " << ls.frames_missing);
    CHECK(late == 0);
    CHECK(bad == 0);
    CHECK(off_grid == 0);
    CHECK(late_max <= s.us(RFC_LATE_TOLERANCE_US));
    CHECK(ls.events_lost == 0);
    CHECK(ls.frames_missing == 0);
    CHECK(ls.frames_unreported == 0);

    std::vector<Event> after;
    const int64_t d = s.silence(250, after);
    const int64_t expect = static_cast<int64_t>(s.us(250'000)) + 1; // the first tick past the timeout
    MESSAGE("MASTER host silence: FAULT " << d << " ticks after the last command, " << expect
                                          << " expected (+" << static_cast<double>(d - expect) * 1e3 / static_cast<double>(s.us(1000))
                                          << " us)");
    CHECK(d >= expect);
    CHECK(d <= expect + static_cast<int64_t>(s.us(2))); // spin-to-tick: within 2 us
    mculink::Status st;
    REQUIRE(s.link.get_status(&st) == 0);
    CHECK_FALSE(st.leds_on);
    CHECK(st.trigger_mode == RFC_TRIG_IDLE);
    CHECK(st.fault == RFC_FAULT_HOST_SILENT);
}

TEST_CASE("QEMU -icount, CONTINUOUS at the shortest PWM period: PING answered in time, exact host-silence fault") {
    Session s;
    mculink::Timing t;
    t.frame_period_us = 33333;
    t.exposure_us = 10000;
    t.flash_delay_us = 1000;
    t.flash_window_us = 5000;
    t.pwm_period_us = RFC_PWM_PERIOD_MIN_US; // 100 us: 24 edges per period, some 2.8 us apart
    const mculink::Duties hbar = mcutest::pattern_hbar();
    s.start(t, mcutest::pattern_h(), &hbar, mculink::TriggerMode::Continuous, mculink::SelectMode::Command);

    std::vector<Event> ev;
    uint32_t retx = 0;
    Rtt rtt = s.ping_for(400, ev, retx);
    const auto& ls = s.link.stats();
    MESSAGE("CONTINUOUS 100 us: " << rtt.ms.size() << " pings, round trip p50 " << rtt.pct(0.5) << " ms, p99 "
                                  << rtt.pct(0.99) << " ms, max " << rtt.pct(1.0) << " ms; retransmits "
                                  << retx << ", timeouts " << ls.timeouts);
    check_answered(rtt, retx);
    mculink::Status st;
    REQUIRE(s.link.get_status(&st) == 0);
    CHECK(st.trigger_mode == RFC_TRIG_CONTINUOUS);
    CHECK(st.fault == RFC_FAULT_NONE);
    for (const auto& e : ev) CHECK(e.type != Event::Type::Flash); // continuous PWM sends none

    std::vector<Event> after;
    const int64_t d = s.silence(250, after);
    const int64_t expect = static_cast<int64_t>(s.us(250'000)) + 1;
    MESSAGE("CONTINUOUS host silence: FAULT " << d << " ticks after the last command, " << expect
                                              << " expected (+" << static_cast<double>(d - expect) * 1e3 / static_cast<double>(s.us(1000))
                                              << " us)");
    CHECK(d >= expect);
    // The deadline may fall inside a chain of PWM edges: at most the chain budget plus the main
    // loop's slot (RFC_ISR_BUDGET_US + RFC_MAIN_SLOT_US = 70 us) late.
    CHECK(d <= expect + static_cast<int64_t>(s.us(70)));
    REQUIRE(s.link.get_status(&st) == 0);
    CHECK_FALSE(st.leds_on);
    CHECK(st.trigger_mode == RFC_TRIG_IDLE);
}

TEST_CASE("QEMU -icount, CONTINUOUS 100 us with an edge every 4 us all period long: the chain budget keeps PING answered") {
    // Channel k (1..24) off after 4k us: 24 clears 4 us apart, then the next period's set 4 us
    // after the last: every deadline is within the 5 us spin window of the one before.
    mculink::Duties comb{};
    for (unsigned c = 0; c < RFC_CHANNELS; ++c)
        comb[c] = static_cast<uint16_t>(std::lround((c + 1) * 4.0 / 100.0 * RFC_DUTY_MAX));
    Session s;
    mculink::Timing t;
    t.frame_period_us = 33333;
    t.exposure_us = 10000;
    t.flash_delay_us = 1000;
    t.flash_window_us = 5000;
    t.pwm_period_us = RFC_PWM_PERIOD_MIN_US;
    s.start(t, comb, nullptr, mculink::TriggerMode::Continuous, mculink::SelectMode::Command);
    std::vector<Event> ev;
    uint32_t retx = 0;
    // The main loop has about 10 us in 70 here (RFC_MAIN_SLOT_US after RFC_ISR_BUDGET_US): every
    // PING is answered (ping_for requires it, retries included); without the budget none is.
    Rtt rtt = s.ping_for(300, ev, retx);
    MESSAGE("CONTINUOUS 100 us, 4 us comb: " << rtt.ms.size() << " pings, round trip p50 " << rtt.pct(0.5)
                                             << " ms, max " << rtt.pct(1.0) << " ms; retransmits " << retx);
    CHECK(s.link.stats().timeouts == 0);
    CHECK_MESSAGE(rtt.pct(0.5) < 50.0 * rtt.slowdown, "emulated " << rtt.slowdown << "x slower than real time");
    mculink::Status st;
    REQUIRE(s.link.get_status(&st) == 0);
    CHECK(st.trigger_mode == RFC_TRIG_CONTINUOUS);
    CHECK(st.fault == RFC_FAULT_NONE);
    REQUIRE(s.link.stop() == 0);
}

int main(int argc, char** argv) { return mcutest::qemu_test_main(argc, argv); }
