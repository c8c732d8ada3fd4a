// SPDX-License-Identifier: MIT
// A simulated GPIO chip for tests and the virtual rig.
#include "rfcam/gpio/sim_gpio_chip.hpp"

#include <cerrno>
#include <chrono>

namespace rfcam::gpio {

int SimGpioChip::fail(int err, const std::string& what) {
    error_ = "gpio (sim): " + what;
    return err;
}

int SimGpioChip::request_output(unsigned line, bool initial) {
    std::function<void(unsigned, bool)> cb;
    {
        std::lock_guard lock(mutex_);
        if (line >= lines_) return fail(-EINVAL, "no line " + std::to_string(line));
        if (outputs_.count(line) || inputs_.count(line)) return fail(-EBUSY, "line " + std::to_string(line) + " already requested");
        outputs_[line] = initial;
        cb = on_output_;
    }
    if (cb) cb(line, initial);
    return 0;
}

int SimGpioChip::set_value(unsigned line, bool value) {
    std::function<void(unsigned, bool)> cb;
    {
        std::lock_guard lock(mutex_);
        auto it = outputs_.find(line);
        if (it == outputs_.end()) return fail(-EINVAL, "line " + std::to_string(line) + " is not a requested output");
        it->second = value;
        cb = on_output_;
    }
    if (cb) cb(line, value);
    return 0;
}

int SimGpioChip::request_events(unsigned line) {
    std::lock_guard lock(mutex_);
    if (line >= lines_) return fail(-EINVAL, "no line " + std::to_string(line));
    if (outputs_.count(line) || inputs_.count(line)) return fail(-EBUSY, "line " + std::to_string(line) + " already requested");
    inputs_.insert(line);
    return 0;
}

int SimGpioChip::wait_event(GpioEvent& out, int timeout_ms) {
    std::unique_lock lock(mutex_);
    if (inputs_.empty()) return fail(-EINVAL, "no event line requested");
    if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return !events_.empty(); })) return 0;
    out = events_.front();
    events_.pop_front();
    return 1;
}

void SimGpioChip::inject_edge(unsigned line, bool rising, std::uint64_t timestamp_ns) {
    {
        std::lock_guard lock(mutex_);
        if (!inputs_.count(line)) return;
        if (events_.size() >= 1024) events_.pop_front(); // the kernel's queue is bounded too
        events_.push_back({line, rising, timestamp_ns});
    }
    cv_.notify_all();
}

void SimGpioChip::on_output(std::function<void(unsigned, bool)> f) {
    std::lock_guard lock(mutex_);
    on_output_ = std::move(f);
}

bool SimGpioChip::value(unsigned line) const {
    std::lock_guard lock(mutex_);
    auto it = outputs_.find(line);
    return it != outputs_.end() && it->second;
}

} // namespace rfcam::gpio
