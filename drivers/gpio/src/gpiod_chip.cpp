// SPDX-License-Identifier: MIT
// GPIO on a real chip through libgpiod 1.6's C API.
#include "rfcam/gpio/gpiod_chip.hpp"

#include <gpiod.h>

#include <cerrno>
#include <cstring>
#include <ctime>
#include <poll.h>
#include <sys/stat.h>
#include <vector>

namespace rfcam::gpio {

namespace {
// libgpiod 1.6 (GPIO uAPI v1) stamps events with CLOCK_MONOTONIC; the project's clock is
// CLOCK_BOOTTIME. They differ by the time spent suspended, constant while running.
std::int64_t boottime_minus_monotonic_ns() {
    timespec b{}, m{};
    clock_gettime(CLOCK_BOOTTIME, &b);
    clock_gettime(CLOCK_MONOTONIC, &m);
    return (static_cast<std::int64_t>(b.tv_sec) - m.tv_sec) * 1'000'000'000 + (b.tv_nsec - m.tv_nsec);
}
} // namespace

GpiodChip::~GpiodChip() {
    for (auto& [n, l] : outputs_) gpiod_line_release(l);
    for (auto& [n, l] : inputs_) gpiod_line_release(l);
    if (chip_) gpiod_chip_close(chip_);
}

int GpiodChip::fail(int err, const std::string& what) {
    error_ = "gpio: " + what;
    return err;
}

int GpiodChip::open(const std::string& name_or_path, std::string consumer) {
    consumer_ = std::move(consumer);
    name_ = name_or_path;
    const std::string path = name_or_path.rfind("/", 0) == 0 ? name_or_path : "/dev/" + name_or_path;
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
        return fail(-ENOENT, path + " does not exist (no GPIO chip '" + name_or_path +
                                 "'; `gpiodetect` lists the chips, the rfcamd user needs group gpio)");
    chip_ = name_or_path.rfind("/", 0) == 0 ? gpiod_chip_open(path.c_str()) : gpiod_chip_open_by_name(name_or_path.c_str());
    if (!chip_) return fail(-errno, "cannot open " + path + ": " + std::strerror(errno));
    return 0;
}

gpiod_line* GpiodChip::line(unsigned offset) {
    if (!chip_) {
        error_ = "gpio: chip not open";
        return nullptr;
    }
    if (offset >= gpiod_chip_num_lines(chip_)) {
        error_ = "gpio: " + name_ + " has " + std::to_string(gpiod_chip_num_lines(chip_)) + " lines, no line " +
                 std::to_string(offset);
        return nullptr;
    }
    gpiod_line* l = gpiod_chip_get_line(chip_, offset);
    if (!l) error_ = "gpio: " + name_ + " line " + std::to_string(offset) + ": " + std::strerror(errno);
    return l;
}

int GpiodChip::request_output(unsigned offset, bool initial) {
    gpiod_line* l = line(offset);
    if (!l) return -EINVAL;
    if (gpiod_line_request_output(l, consumer_.c_str(), initial ? 1 : 0) < 0)
        return fail(-errno, name_ + " line " + std::to_string(offset) + " as output: " + std::strerror(errno) +
                                " (in use by another consumer?)");
    outputs_[offset] = l;
    return 0;
}

int GpiodChip::set_value(unsigned offset, bool value) {
    auto it = outputs_.find(offset);
    if (it == outputs_.end()) return fail(-EINVAL, "line " + std::to_string(offset) + " is not a requested output");
    if (gpiod_line_set_value(it->second, value ? 1 : 0) < 0) return fail(-errno, std::strerror(errno));
    return 0;
}

int GpiodChip::request_events(unsigned offset) {
    gpiod_line* l = line(offset);
    if (!l) return -EINVAL;
    if (gpiod_line_request_both_edges_events(l, consumer_.c_str()) < 0)
        return fail(-errno, name_ + " line " + std::to_string(offset) + " for edge events: " + std::strerror(errno));
    inputs_[offset] = l;
    return 0;
}

int GpiodChip::wait_event(GpioEvent& out, int timeout_ms) {
    if (inputs_.empty()) return fail(-EINVAL, "no event line requested");
    std::vector<pollfd> fds;
    std::vector<std::pair<unsigned, gpiod_line*>> lines(inputs_.begin(), inputs_.end());
    for (auto& [n, l] : lines) fds.push_back({gpiod_line_event_get_fd(l), POLLIN, 0});
    int r = ::poll(fds.data(), fds.size(), timeout_ms);
    if (r < 0) return errno == EINTR ? 0 : fail(-errno, std::string("poll: ") + std::strerror(errno));
    if (r == 0) return 0;
    for (std::size_t i = 0; i < fds.size(); ++i) {
        if (!(fds[i].revents & POLLIN)) continue;
        gpiod_line_event ev{};
        if (gpiod_line_event_read(lines[i].second, &ev) < 0) return fail(-errno, std::strerror(errno));
        out.line = lines[i].first;
        out.rising = ev.event_type == GPIOD_LINE_EVENT_RISING_EDGE;
        const std::int64_t mono = static_cast<std::int64_t>(ev.ts.tv_sec) * 1'000'000'000 + ev.ts.tv_nsec;
        out.timestamp_ns = static_cast<std::uint64_t>(mono + boottime_minus_monotonic_ns());
        return 1;
    }
    return 0;
}

std::string GpiodChip::describe() const {
    if (!chip_) return "gpiod (closed)";
    return std::string("gpiod ") + gpiod_chip_name(chip_) + " (" + gpiod_chip_label(chip_) + ")";
}

} // namespace rfcam::gpio
