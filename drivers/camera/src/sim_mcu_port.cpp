// SPDX-License-Identifier: MIT
// A serial wire between the host and the virtual rig's simulated MCU.
#include "rfcam/camera/sim_mcu_port.hpp"

#include "rfcam/camera/clock.hpp"

#include <algorithm>
#include <cerrno>
#include <chrono>

namespace rfcam::camera {

int SimMcuPort::write(std::span<const std::uint8_t> bytes) {
    {
        std::lock_guard lock(wire_->mutex);
        if (wire_->closed) return -EIO;
        if (wire_->to_mcu.size() + bytes.size() > SimMcuWire::kMaxBuffered) return -EIO;
        wire_->to_mcu.insert(wire_->to_mcu.end(), bytes.begin(), bytes.end());
    }
    wire_->to_mcu_cv.notify_one();
    return 0;
}

int SimMcuPort::read(std::span<std::uint8_t> buffer, int timeout_ms) {
    std::unique_lock lock(wire_->mutex);
    wire_->to_host_cv.wait_for(lock, std::chrono::milliseconds(std::max(0, timeout_ms)),
                               [&] { return !wire_->to_host.empty() || wire_->closed; });
    if (wire_->to_host.empty()) return wire_->closed ? -EIO : 0;
    const std::size_t n = std::min(buffer.size(), wire_->to_host.size());
    std::copy_n(wire_->to_host.begin(), n, buffer.begin());
    wire_->to_host.erase(wire_->to_host.begin(), wire_->to_host.begin() + static_cast<std::ptrdiff_t>(n));
    return static_cast<int>(n);
}

std::uint64_t SimMcuPort::now_ns() const { return boottime_ns(); }

} // namespace rfcam::camera
