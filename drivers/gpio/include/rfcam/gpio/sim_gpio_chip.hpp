// SPDX-License-Identifier: MIT
// A simulated GPIO chip for tests and the virtual rig (no gpio-sim module on these machines).
#pragma once

#include "rfcam/gpio/gpio_chip.hpp"

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <set>

namespace rfcam::gpio {

class SimGpioChip final : public GpioChip {
public:
    explicit SimGpioChip(unsigned lines = 32) : lines_(lines) {}

    int request_output(unsigned line, bool initial) override;
    int set_value(unsigned line, bool value) override;
    int request_events(unsigned line) override;
    int wait_event(GpioEvent& out, int timeout_ms) override;
    [[nodiscard]] std::string describe() const override { return "simulated gpio chip"; }
    [[nodiscard]] const std::string& error() const override { return error_; }

    /// The other side of the wire: an edge arrives on an input line (ignored unless requested).
    void inject_edge(unsigned line, bool rising, std::uint64_t timestamp_ns);
    /// Called on every output change (e.g. wired to SimMcu::set_pattern_select).
    void on_output(std::function<void(unsigned line, bool value)> f);
    [[nodiscard]] bool value(unsigned line) const;

private:
    int fail(int err, const std::string& what);

    unsigned lines_;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::map<unsigned, bool> outputs_;
    std::set<unsigned> inputs_;
    std::deque<GpioEvent> events_;
    std::function<void(unsigned, bool)> on_output_;
    std::string error_;
};

} // namespace rfcam::gpio
