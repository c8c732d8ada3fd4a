// SPDX-License-Identifier: MIT
// The TCP stream server: many clients on one poll() thread, newest frame only, slow clients skip.
//
// Each client has one output buffer. A subscribed client is handed a frame
// only when its buffer has drained; by then the newest frame is sent and the
// ones in between are skipped (and counted), so a client that reads slowly or
// not at all costs the others nothing and the pipeline never waits. Limits:
// request size, idle time (no request while not subscribed), send stall
// time, client count; optional shared token (HELLO first).
#pragma once

#include "config.hpp"
#include "edge_frame.hpp"
#include "health.hpp"

#include <atomic>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

namespace rfcam::daemon {

class StreamServer {
public:
    using JsonFn = std::function<std::string()>;
    StreamServer(const ServerSettings& settings, Health& health, JsonFn info, JsonFn status);
    ~StreamServer();

    /// Binds and listens, starts the network thread. 0 or a negative errno (error()).
    int start();
    void stop();
    /// Makes `frame` the newest; the network thread sends it to subscribers.
    void publish(std::shared_ptr<EdgeFrame> frame);
    [[nodiscard]] int port() const { return port_; }
    [[nodiscard]] const std::string& error() const { return error_; }

private:
    struct Client;
    void loop();
    bool read_client(Client& c);
    bool handle(Client& c, const proto::Header& h, std::span<const std::uint8_t> payload);
    void queue_frame(Client& c, const std::shared_ptr<EdgeFrame>& f, std::uint32_t request_id);
    bool flush(Client& c);
    void reply_json(Client& c, std::uint16_t type, std::uint32_t id, const std::string& json);

    ServerSettings settings_;
    Health& health_;
    JsonFn info_, status_;
    int listen_fd_ = -1;
    int wake_fd_ = -1;
    int port_ = 0;
    std::thread thread_;
    std::atomic<bool> stop_{false};
    std::mutex latest_mutex_;
    std::shared_ptr<EdgeFrame> latest_;
    std::string error_;
};

} // namespace rfcam::daemon
