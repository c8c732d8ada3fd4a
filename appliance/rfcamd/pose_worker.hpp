// SPDX-License-Identifier: MIT
// Bin picking in rfcamd (docs/picking.md, "In the daemon"): a pose worker thread that matches part
// models against the newest edge frame whenever it is idle, and the POSES document it publishes.
//
// Matching takes seconds per frame (docs/picking.md), so it runs on its own
// thread at a lower priority, never on the capture, extraction or network
// threads: when idle the worker takes the newest published frame (the frames
// published meanwhile are skipped and counted), copies its labels, matches,
// and swaps the finished result's POSES JSON in under a mutex. The network
// thread only copies that text (GET_POSES). stop() sets the matcher's cancel
// flag, so a frame in progress ends at its next check (well under a second).
#pragma once

#include "config.hpp"
#include "edge_frame.hpp"
#include "rfcam/pose/matcher.hpp"
#include "stream_server.hpp"

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

namespace rfcam::daemon {

/// One finished frame of the pose worker.
struct PoseResult {
    proto::FrameMeta frame;         // the edge frame matched (frame_id, sequences, timestamps, published_ns, size)
    std::uint64_t finished_ns = 0;  // CLOCK_BOOTTIME when the poses were done
    double compute_ms = 0.0;        // from taking the frame to the result (line fitting .. refinement)
    pose::MatchStats stats;
    bool directed = true;
    pose::Intrinsics camera;
    std::vector<std::string> models;
    int templates = 0;
    std::vector<pose::Detection> detections; // best first
};

/// The POSES reply's JSON (docs/protocol.md): frame_id, m1_sequence, m2_sequence,
/// timestamp_ns (the newer frame's exposure start), m1_timestamp_ns, m2_timestamp_ns,
/// published_ns, finished_ns, compute_ms, matching_ms, width, height, camera, matching,
/// models, templates, image_segments, and detections (picking::detection_json), one line.
std::string poses_json(const PoseResult& r);

class PoseWorker {
public:
    using LatestFn = std::function<std::shared_ptr<EdgeFrame>()>;
    /// `models` loaded from settings.models; `latest` gives the newest published frame (or null).
    PoseWorker(const PickingSettings& settings, std::vector<pose::PartModel> models, const Rig& rig, double ring_radius_mm,
               LatestFn latest);
    ~PoseWorker();
    PoseWorker(const PoseWorker&) = delete;
    PoseWorker& operator=(const PoseWorker&) = delete;

    void start();
    /// Cancels the frame in progress and joins the thread. Safe to call twice.
    void stop();
    /// A new frame was published (wakes the worker when it is idle; cheap, any thread).
    void notify();

    /// What GET_POSES answers: code 0 and the POSES JSON of the newest result,
    /// or an error code (not_ready before the first result) and its message.
    [[nodiscard]] RequestHandler::PosesReply answer() const;
    /// STATUS's `picking` object.
    [[nodiscard]] nlohmann::ordered_json status() const;
    /// The same object when picking is off (no worker): the same keys, all zero.
    [[nodiscard]] static nlohmann::ordered_json status_disabled();

private:
    void loop();
    bool prepare(int width, int height, std::string& error);

    PickingSettings settings_;
    std::vector<pose::PartModel> models_;
    Rig rig_;
    double ring_radius_mm_ = 30.0;
    LatestFn latest_;
    std::unique_ptr<pose::Matcher> matcher_;
    pose::Intrinsics camera_;

    std::thread thread_;
    std::atomic<bool> stop_{false};
    std::mutex wake_mutex_;
    std::condition_variable wake_cv_;
    bool woken_ = false;

    mutable std::mutex result_mutex_;
    std::shared_ptr<const std::string> result_; // POSES JSON of the newest result
    std::string failure_;                       // why no result can come (templates failed), under result_mutex_

    std::atomic<std::uint64_t> results_{0}, failures_{0}, skipped_{0}, last_frame_id_{0}, last_detections_{0};
    std::atomic<std::uint64_t> compute_us_last_{0}, compute_us_max_{0}, compute_us_total_{0};
    std::atomic<int> templates_{0};
    std::atomic<bool> busy_{false};
};

} // namespace rfcam::daemon
