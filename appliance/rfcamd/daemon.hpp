// SPDX-License-Identifier: MIT
// rfcamd as a library: builds the drivers from the configuration and runs capture, extraction and network threads.
//
//   camera --> capture thread (tag, pair) --[bounded queue, 2 pairs]--> extraction thread
//          --> newest-frame slot --> network thread --> clients
// The LED controller has its own thread (MCU events -> ReportBook).
#pragma once

#include "config.hpp"
#include "health.hpp"

#include <memory>
#include <string>

namespace rfcam::camera {
class VirtualRigCamera;
}

namespace rfcam::daemon {

class Daemon {
public:
    explicit Daemon(DaemonConfig config);
    ~Daemon();
    Daemon(const Daemon&) = delete;
    Daemon& operator=(const Daemon&) = delete;

    /// Opens the devices and starts every thread. 0 or a negative errno; error() says what failed.
    int start();
    /// Stops the threads (LEDs off, camera stopped, clients closed). Safe to call twice.
    void stop();
    /// True while the capture loop runs (false after a fatal camera error).
    [[nodiscard]] bool healthy() const;
    [[nodiscard]] const std::string& error() const;
    [[nodiscard]] int port() const;
    /// The HTTP server's port (docs/http.md); 0 when it is off.
    [[nodiscard]] int http_port() const;
    [[nodiscard]] const Health& health() const;
    /// The status document (JSON) a STATUS reply carries.
    [[nodiscard]] std::string status_json() const;
    /// The virtual-rig camera, when that is the backend (tests read its truth).
    [[nodiscard]] camera::VirtualRigCamera* virtual_rig() const;
    /// Logs the health counters on one line.
    void log_health() const;

private:
    struct Impl;
    std::unique_ptr<Impl> impl_;
};

} // namespace rfcam::daemon
