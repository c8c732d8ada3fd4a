// SPDX-License-Identifier: MIT
// The HTTP server (libmicrohttpd): the live view page, its MJPEG stream, snapshots, STATUS, INFO, metrics.
//
// One network thread (libmicrohttpd's internal polling thread, epoll) serves
// every connection without blocking; one encoder thread renders and encodes.
// A live frame is rendered and JPEG-encoded once per published frame (newest
// wins, only while a viewer is open) and shared by every viewer: a viewer is
// handed the newest encoded frame when it has sent the previous one, so a
// slow browser skips frames and costs the others, the TCP clients and the
// pipeline nothing. Snapshots are encoded on the encoder thread too (the
// request is suspended meanwhile), once per frame and layer set.
// A connection is accepted by a gate thread that holds it until its first
// request line has arrived (peeked, not read) and looks like HTTP: a
// malformed one is answered 400 (a too-long one 431, none in time 408) and
// closed there; the rest are handed to libmicrohttpd.
// docs/http.md describes the endpoints and the limits.
#pragma once

#include "config.hpp"
#include "edge_frame.hpp"
#include "health.hpp"
#include "http_metrics.hpp"
#include "rfcam/pipeline/extractor.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

struct MHD_Daemon;
struct MHD_Connection;

namespace rfcam::daemon {

/// The single self-contained page served at `/` (no external assets).
const std::string& live_view_page();

class HttpServer {
public:
    struct Hooks {
        std::function<std::string()> info, status; // the INFO and STATUS JSON of the TCP protocol
        std::function<DaemonGauges()> gauges;       // for /metrics
    };
    HttpServer(const HttpSettings& settings, const Rig& rig, Health& health, Hooks hooks);
    ~HttpServer();
    HttpServer(const HttpServer&) = delete;
    HttpServer& operator=(const HttpServer&) = delete;

    /// Binds, listens, starts the network and encoder threads. 0 or a negative errno (error()).
    int start();
    /// Ends every connection (streams included) and joins the threads. Safe to call twice.
    void stop();
    /// Makes `frame` the newest (any thread; the frame is immutable from now on).
    void publish(const std::shared_ptr<EdgeFrame>& frame);
    [[nodiscard]] int port() const { return port_; }
    [[nodiscard]] const std::string& error() const { return error_; }
    [[nodiscard]] const HttpMetrics& metrics() const { return metrics_; }

    struct Request; // one request's state (internal)
    struct Stream;  // one live view's state (internal)
    struct Part;    // one encoded live frame (internal)
    struct Snapshot; // one snapshot job (internal)

private:
    friend struct HttpCallbacks;
    void encoder_loop();
    void gate_loop();
    void encode_live(const std::shared_ptr<EdgeFrame>& f);
    void encode_snapshot(Snapshot& s);
    void resume_all_locked();

    HttpSettings settings_;
    Rig rig_;
    Health& health_;
    Hooks hooks_;
    HttpMetrics metrics_;
    MHD_Daemon* mhd_ = nullptr;
    int listen_fd_ = -1;
    int gate_wake_fd_ = -1;
    std::atomic<bool> gate_stop_{false};
    std::thread gate_;
    int port_ = 0;
    std::string error_;

    // Everything below under mutex_.
    std::mutex mutex_;
    std::condition_variable cv_;
    bool stopping_ = false;
    std::shared_ptr<EdgeFrame> latest_;     // the newest published frame
    std::uint64_t live_done_id_ = 0;        // the newest frame id encoded for the live view
    std::shared_ptr<const Part> part_;      // the newest encoded live frame
    std::vector<Stream*> streams_;          // open live views
    std::deque<std::shared_ptr<Snapshot>> snapshot_jobs_;
    std::vector<std::shared_ptr<Snapshot>> snapshot_waiting_; // suspended snapshot requests
    std::shared_ptr<Snapshot> snapshot_cache_; // the last one made (same frame and layers: served again)
    std::thread encoder_;
};

} // namespace rfcam::daemon
