// SPDX-License-Identifier: MIT
// The host clock every timestamp uses: CLOCK_BOOTTIME in nanoseconds (libcamera's SensorTimestamp domain).
#pragma once

#include <cstdint>
#include <ctime>

namespace rfcam::camera {

inline std::uint64_t boottime_ns() {
    timespec ts{};
    clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000'000u + static_cast<std::uint64_t>(ts.tv_nsec);
}

} // namespace rfcam::camera
