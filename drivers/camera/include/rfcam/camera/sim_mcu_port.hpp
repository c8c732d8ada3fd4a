// SPDX-License-Identifier: MIT
// A serial wire between the host and the virtual rig's simulated MCU, safe across threads.
//
// The virtual rig runs the firmware core (SimMcu) on its own thread in step
// with the host clock; the daemon's MCU link talks to it through this
// Transport exactly as it talks to /dev/ttyACM0: bytes in, bytes out, host
// time. (mculink::SimTransport, by contrast, runs the MCU inside read() on
// virtual time: right for single-threaded tests, wrong for a live rig.)
#pragma once

#include <transport.hpp>

#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace rfcam::camera {

/// The shared state of the wire: one buffer per direction.
struct SimMcuWire {
    std::mutex mutex;
    std::condition_variable to_host_cv;
    std::condition_variable to_mcu_cv;
    std::vector<std::uint8_t> to_mcu;
    std::vector<std::uint8_t> to_host;
    bool closed = false;
    static constexpr std::size_t kMaxBuffered = 1 << 20; // a stuck reader must not grow memory without bound
};

class SimMcuPort final : public mculink::Transport {
public:
    explicit SimMcuPort(std::shared_ptr<SimMcuWire> wire) : wire_(std::move(wire)) {}
    int write(std::span<const std::uint8_t> bytes) override;
    int read(std::span<std::uint8_t> buffer, int timeout_ms) override;
    int reopen() override { return 0; }
    [[nodiscard]] std::uint64_t now_ns() const override;

private:
    std::shared_ptr<SimMcuWire> wire_;
};

} // namespace rfcam::camera
