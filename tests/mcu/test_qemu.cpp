// SPDX-License-Identifier: MIT
// Integration: the real STM32F405 ELF under qemu-system-arm (netduinoplus2), driven over a pty.
#define DOCTEST_CONFIG_IMPLEMENT
#include "qemu_firmware.hpp"
#include "mcu_test_util.hpp"

#include <doctest/doctest.h>
#include <serial_port.hpp>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <algorithm>
#include <regex>
#include <string>
#include <sys/wait.h>
#include <unistd.h>

using namespace rfcam;
using mculink::Event;

namespace {

using Clock = std::chrono::steady_clock;

// qemu-system-arm with USART1 on a pty. The destructor always kills it.
class Qemu {
public:
    Qemu(const std::string& qemu, const std::string& elf) {
        int out[2];
        REQUIRE(::pipe(out) == 0);
        pid_ = ::fork();
        REQUIRE(pid_ >= 0);
        if (pid_ == 0) {
            ::dup2(out[1], 1);
            ::dup2(out[1], 2);
            ::close(out[0]);
            ::close(out[1]);
            int devnull = ::open("/dev/null", O_RDONLY);
            if (devnull >= 0) ::dup2(devnull, 0);
            ::execl(qemu.c_str(), qemu.c_str(), "-M", "netduinoplus2", "-nographic", "-monitor",
                    "none", "-serial", "pty", "-kernel", elf.c_str(), static_cast<char*>(nullptr));
            ::_exit(127);
        }
        ::close(out[1]);
        out_ = out[0];
        // "char device redirected to /dev/pts/N (label serial0)", within 10 s.
        std::string text;
        auto end = Clock::now() + std::chrono::seconds(10);
        std::smatch m;
        const std::regex re("(/dev/pts/[0-9]+)");
        while (Clock::now() < end) {
            pollfd p{out_, POLLIN, 0};
            if (::poll(&p, 1, 100) <= 0) continue;
            char buf[256];
            ssize_t n = ::read(out_, buf, sizeof buf);
            if (n <= 0) break;
            text.append(buf, static_cast<size_t>(n));
            if (std::regex_search(text, m, re)) {
                pty_ = m[1];
                break;
            }
        }
        INFO("qemu said: " << text);
        REQUIRE(!pty_.empty());
    }
    ~Qemu() {
        if (pid_ > 0) {
            ::kill(pid_, SIGKILL);
            ::waitpid(pid_, nullptr, 0);
        }
        if (out_ >= 0) ::close(out_);
    }
    const std::string& pty() const { return pty_; }

private:
    pid_t pid_ = -1;
    int out_ = -1;
    std::string pty_;
};

double seconds_since(Clock::time_point t) {
    return std::chrono::duration<double>(Clock::now() - t).count();
}

} // namespace

TEST_CASE("firmware under QEMU: identify, 30 fps trigger master, flash reports, LEDs off on silence") {
    Qemu qemu(RFCAM_QEMU_SYSTEM_ARM, mcutest::elf_path());
    auto port = std::make_unique<mculink::SerialPort>();
    REQUIRE_MESSAGE(port->open(qemu.pty(), 115200) == 0, port->error());
    mculink::McuLink::Options opt;
    opt.reply_timeout_ms = 250; // emulated time is loose; the retries cover a slow start
    opt.retries = 8;
    mculink::McuLink link(std::move(port), opt);

    mculink::Identity id;
    REQUIRE_MESSAGE(link.identify(&id) == 0, link.error());
    CHECK(id.board == "stm32f405");
    CHECK((id.board_flags & RFC_BOARD_EMULATED) != 0);
    CHECK(id.channels == 24);
    REQUIRE(id.tick_hz > 0);
    MESSAGE("firmware " << int(id.fw_major) << "." << int(id.fw_minor) << "." << int(id.fw_patch)
                        << ", tick_hz " << id.tick_hz);

    // 10 keepalives per timeout: a loaded CI machine may deschedule this process for a few
    // hundred ms, and that must not read as a silent host.
    const uint32_t host_timeout_ms = 1000;
    mculink::Timing t;
    t.frame_period_us = 33333;
    t.exposure_us = 10000;
    t.flash_delay_us = 1000;
    t.flash_window_us = 5000;
    t.pwm_period_us = 1000;
    REQUIRE(link.set_safety(host_timeout_ms) == 0);
    REQUIRE(link.set_timing(t) == 0);
    REQUIRE(link.set_pattern(0, mcutest::pattern_h()) == 0);
    REQUIRE(link.set_pattern(1, mcutest::pattern_hbar()) == 0);
    REQUIRE(link.set_mode(mculink::TriggerMode::Master, mculink::SelectMode::Alternate, 0) == 0);

    // About 3 s of frames, with a keepalive every 100 ms.
    std::vector<Event> flashes;
    const auto start = Clock::now();
    auto next_ping = start;
    while (seconds_since(start) < 3.0) {
        if (Clock::now() >= next_ping) {
            REQUIRE_MESSAGE(link.ping() == 0, link.error());
            next_ping += std::chrono::milliseconds(100);
        }
        auto e = link.next_event(20);
        if (!e) continue;
        if (e->type == Event::Type::Fault) FAIL("unexpected fault " << int(e->fault));
        if (e->type == Event::Type::Flash) flashes.push_back(*e);
    }
    const double wall_s = seconds_since(start);
    REQUIRE(flashes.size() >= 45); // 90 expected; emulation under load may drop some reports

    const uint64_t period_ticks = static_cast<uint64_t>(t.frame_period_us) * id.tick_hz / 1000000u;
    const uint64_t tol_ticks = uint64_t{RFC_LATE_TOLERANCE_US} * id.tick_hz / 1000000u;
    // A frame that started later than the tolerance was moved by its late_ticks; otherwise it
    // sits exactly on the frame grid.
    auto shift = [&](const Event& e) -> int64_t { return e.late_ticks > tol_ticks ? e.late_ticks : 0; };
    size_t exact = 0, late = 0, skipped = 0;
    for (size_t i = 0; i < flashes.size(); ++i) {
        const auto& e = flashes[i];
        late += (e.flags & RFC_FLASH_LATE) != 0;
        skipped += (e.flags & RFC_FLASH_SKIPPED) != 0;
        // Alternate mode: the slot follows the frame counter, skipped frames included.
        CHECK(e.slot == ((e.frame_counter - flashes[0].frame_counter + flashes[0].slot) & 1u));
        if (i == 0) continue;
        const auto& p = flashes[i - 1];
        REQUIRE(e.frame_counter > p.frame_counter);
        const int64_t grid = static_cast<int64_t>(e.frame_counter - p.frame_counter) *
                             static_cast<int64_t>(period_ticks);
        CHECK(static_cast<int64_t>(e.exposure_start_ticks - p.exposure_start_ticks) ==
              grid + shift(e) - shift(p));
        exact += e.frame_counter == p.frame_counter + 1 && shift(e) == 0 && shift(p) == 0;
    }
    std::vector<uint32_t> lates;
    for (const auto& e : flashes) lates.push_back(e.late_ticks);
    std::sort(lates.begin(), lates.end());
    if (std::getenv("RFCAM_QEMU_DEBUG"))
        for (const auto& e : flashes)
            std::printf("fc %u slot %u flags %x late %u lit %u\n", e.frame_counter, e.slot, e.flags,
                        e.late_ticks, e.flash_lit_ticks);
    MESSAGE("late_ticks median " << lates[lates.size() / 2] << " max " << lates.back());
    const auto& first = flashes.front();
    const auto& last = flashes.back();
    const uint64_t frames = last.frame_counter - first.frame_counter;
    const double mean_period_us = static_cast<double>(last.exposure_start_ticks - first.exposure_start_ticks) /
                                  static_cast<double>(frames) * 1e6 / id.tick_hz;
    const double mcu_s = static_cast<double>(last.exposure_start_ticks - first.exposure_start_ticks) / id.tick_hz;
    MESSAGE("flash reports: " << flashes.size() << " in " << wall_s << " s wall, frames "
                              << frames + 1 << ", period " << period_ticks << " ticks expected, mean "
                              << mean_period_us << " us, exact-period pairs " << exact
                              << ", late " << late << ", skipped " << skipped
                              << ", MCU span " << mcu_s << " s, events lost "
                              << link.stats().events_lost);
    CHECK(mean_period_us == doctest::Approx(33333.0).epsilon(0.01));
    // The emulator's clock follows the host's: the MCU's timeline spans about the wall time.
    CHECK(mcu_s > 0.5 * (wall_s - 0.2));
    CHECK(mcu_s < 1.5 * wall_s + 0.2);

    // Silence: within the host timeout (plus emulation slack) the firmware turns the LEDs off.
    const auto quiet = Clock::now();
    std::optional<Event> fault;
    double fault_wall_s = 0;
    size_t flashes_after_fault = 0;
    while (seconds_since(quiet) < 8.0) {
        auto e = link.next_event(50);
        if (!e) {
            if (fault && seconds_since(quiet) > fault_wall_s + 0.5) break; // and nothing since
            continue;
        }
        if (e->type == Event::Type::Fault && !fault) {
            fault = e;
            fault_wall_s = seconds_since(quiet);
        } else if (e->type == Event::Type::Flash && fault) {
            ++flashes_after_fault;
        }
    }
    REQUIRE(fault.has_value());
    MESSAGE("fault " << int(fault->fault) << " leds_off " << fault->leds_off << " detail "
                     << fault->detail << " ms; received " << fault_wall_s
                     << " s after the host went quiet");
    CHECK(fault_wall_s > 0.8 * host_timeout_ms / 1000.0);
    CHECK(fault_wall_s < host_timeout_ms / 1000.0 + 2.0);
    CHECK(fault->fault == RFC_FAULT_HOST_SILENT);
    CHECK(fault->leds_off);
    CHECK(fault->detail == host_timeout_ms);
    CHECK(flashes_after_fault == 0);
    mculink::Status st;
    REQUIRE(link.get_status(&st) == 0);
    CHECK_FALSE(st.leds_on);
    CHECK(st.trigger_mode == RFC_TRIG_IDLE);
    CHECK(st.fault == RFC_FAULT_HOST_SILENT);
}

int main(int argc, char** argv) { return mcutest::qemu_test_main(argc, argv); }
