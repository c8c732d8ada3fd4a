// SPDX-License-Identifier: MIT
// GPIO on a real chip through libgpiod 1.6's C API (/dev/gpiochipN).
#pragma once

#include "rfcam/gpio/gpio_chip.hpp"

#include <map>

struct gpiod_chip;
struct gpiod_line;

namespace rfcam::gpio {

class GpiodChip final : public GpioChip {
public:
    GpiodChip() = default;
    ~GpiodChip() override;
    GpiodChip(const GpiodChip&) = delete;
    GpiodChip& operator=(const GpiodChip&) = delete;

    /// Opens a chip by name ("gpiochip0") or path ("/dev/gpiochip0"). -ENOENT
    /// with an error naming the device when it does not exist.
    int open(const std::string& name_or_path, std::string consumer = "rfcamd");
    int request_output(unsigned line, bool initial) override;
    int set_value(unsigned line, bool value) override;
    int request_events(unsigned line) override;
    int wait_event(GpioEvent& out, int timeout_ms) override;
    [[nodiscard]] std::string describe() const override;
    [[nodiscard]] const std::string& error() const override { return error_; }

private:
    int fail(int err, const std::string& what);
    gpiod_line* line(unsigned offset);

    gpiod_chip* chip_ = nullptr;
    std::string name_;
    std::string consumer_;
    std::map<unsigned, gpiod_line*> outputs_, inputs_;
    std::string error_;
};

} // namespace rfcam::gpio
