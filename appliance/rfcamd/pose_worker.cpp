// SPDX-License-Identifier: MIT
// The pose worker thread: newest edge frame when idle -> directional chamfer matching -> POSES JSON.
#include "pose_worker.hpp"

#include "json_text.hpp"
#include "log.hpp"
#include "picking.hpp"
#include "rfcam/camera/clock.hpp"

#include <pthread.h>
#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <sys/resource.h>
#include <unistd.h>

namespace rfcam::daemon {

std::string poses_json(const PoseResult& r) {
    using json = nlohmann::ordered_json;
    json models = json::array();
    for (const auto& m : r.models) models.push_back(m);
    json det = json::array();
    for (const auto& d : r.detections) det.push_back(picking::detection_json<json>(d, r.camera));
    const json j = {
        {"frame_id", r.frame.frame_id},
        {"m1_sequence", r.frame.m1_sequence},
        {"m2_sequence", r.frame.m2_sequence},
        {"timestamp_ns", std::max(r.frame.m1_timestamp_ns, r.frame.m2_timestamp_ns)},
        {"m1_timestamp_ns", r.frame.m1_timestamp_ns},
        {"m2_timestamp_ns", r.frame.m2_timestamp_ns},
        {"published_ns", r.frame.published_ns},
        {"finished_ns", r.finished_ns},
        {"compute_ms", r.compute_ms},
        {"matching_ms", r.stats.ms_lines + r.stats.ms_transform + r.stats.ms_search + r.stats.ms_refine},
        {"width", r.frame.width},
        {"height", r.frame.height},
        {"camera", {{"focal_px", r.camera.f}, {"cx", r.camera.cx}, {"cy", r.camera.cy}}},
        {"matching", r.directed ? "directed" : "plain"},
        {"models", models},
        {"templates", r.templates},
        {"image_segments", r.stats.image_segments},
        {"detections", det},
    };
    return json_text(j);
}

PoseWorker::PoseWorker(const PickingSettings& settings, std::vector<pose::PartModel> models, const Rig& rig,
                       double ring_radius_mm, LatestFn latest)
    : settings_(settings), models_(std::move(models)), rig_(rig), ring_radius_mm_(ring_radius_mm), latest_(std::move(latest)) {}

PoseWorker::~PoseWorker() { stop(); }

void PoseWorker::start() {
    if (thread_.joinable()) return;
    stop_ = false;
    thread_ = std::thread([this] { loop(); });
}

void PoseWorker::stop() {
    stop_ = true; // also the matcher's cancel flag
    notify();
    if (thread_.joinable()) thread_.join();
}

void PoseWorker::notify() {
    {
        std::lock_guard lock(wake_mutex_);
        woken_ = true;
    }
    wake_cv_.notify_one();
}

bool PoseWorker::prepare(int width, int height, std::string& error) {
    pose::Intrinsics cam = pose::Intrinsics::for_size(width, height);
    if (settings_.focal_px > 0) cam.f = settings_.focal_px;
    pose::MatchParams mp;
    mp.ring_radius_mm = ring_radius_mm_;
    mp.depths_mm = settings_.depths_mm;
    mp.tilt_steps = settings_.tilt_steps;
    mp.max_candidates = settings_.max_candidates;
    mp.max_detections = settings_.max_detections;
    if (settings_.floor_depth_mm > 0) mp.use_support = true, mp.support = pose::SupportPlane::at_depth(settings_.floor_depth_mm);
    if (!settings_.directed) mp.chamfer.directed = false, mp.chamfer.channels /= 2;
    if (!settings_.shading) mp.shading_margin_px = 0.0;
    auto m = std::make_unique<pose::Matcher>();
    const auto t0 = std::chrono::steady_clock::now();
    for (const auto& model : models_) {
        if (stop_) return false;
        if (auto e = m->add_model(model, cam, mp); !e.empty()) {
            error = "picking.models: " + model.name + ": " + e;
            return false;
        }
    }
    m->set_cancel_flag(&stop_);
    matcher_ = std::move(m);
    camera_ = cam;
    templates_ = matcher_->templates();
    RFCAM_LOG(Pipeline, Info) << "picking: " << matcher_->templates() << " templates of " << models_.size() << " model(s) for "
                              << width << "x" << height << " (f " << cam.f << " px) in "
                              << std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()
                              << " ms";
    return true;
}

void PoseWorker::loop() {
    pthread_setname_np(pthread_self(), "rfcamd-poses"); // for top -H, perf and gdb
    // Below capture and extraction: on a busy board the frame rate comes first
    // (Linux: a thread's nice value is its own).
    if (settings_.nice > 0 && ::setpriority(PRIO_PROCESS, static_cast<id_t>(::gettid()), settings_.nice) != 0) {
        RFCAM_LOG(Pipeline, Warn) << "picking: cannot lower the pose worker's priority: " << std::strerror(errno);
    }
    std::uint64_t last_id = 0;
    Plane<std::uint8_t> labels, white;
    std::vector<std::string> names;
    for (const auto& m : models_) names.push_back(m.name);
    while (!stop_) {
        {
            std::unique_lock lock(wake_mutex_);
            wake_cv_.wait_for(lock, std::chrono::milliseconds(200), [&] { return woken_ || stop_.load(); });
            woken_ = false;
        }
        if (stop_) break;
        PoseResult r;
        {
            // Take the newest frame: copy its labels and let it go (the pool reuses it).
            std::shared_ptr<EdgeFrame> f = latest_ ? latest_() : nullptr;
            if (!f || f->meta.frame_id <= last_id) continue;
            r.frame = f->meta;
            labels = f->labels;
            // The shading check's image: M1's brightness (the frame holds M1 only).
            if (settings_.shading) pose::white_image(f->m1.view(), ColorView{}, white);
        }
        const auto t0 = std::chrono::steady_clock::now();
        busy_ = true;
        skipped_ += r.frame.frame_id - last_id - 1;
        last_id = r.frame.frame_id;
        if (!matcher_ || camera_.width != labels.width() || camera_.height != labels.height()) {
            std::string err;
            if (!prepare(labels.width(), labels.height(), err)) {
                busy_ = false;
                if (stop_) break;
                RFCAM_LOG(Pipeline, Error) << "picking: " << err << ": no poses";
                std::lock_guard lock(result_mutex_);
                failure_ = err;
                ++failures_;
                break;
            }
        }
        matcher_->set_shading_image(white.width() == labels.width() && white.height() == labels.height() ? white.view()
                                                                                                        : ConstByteView{});
        const std::string err = matcher_->detect(labels.view(), rig_, r.detections, &r.stats);
        busy_ = false;
        if (stop_) break; // cancelled (or finished as the stop came): not published
        if (!err.empty()) {
            ++failures_;
            RFCAM_LOG(Pipeline, Warn) << "picking: frame " << r.frame.frame_id << ": " << err;
            continue;
        }
        r.finished_ns = camera::boottime_ns();
        r.compute_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
        r.directed = settings_.directed;
        r.camera = camera_;
        r.models = names;
        r.templates = matcher_->templates();
        auto text = std::make_shared<const std::string>(poses_json(r));
        {
            std::lock_guard lock(result_mutex_);
            result_ = std::move(text);
        }
        const auto us = static_cast<std::uint64_t>(r.compute_ms * 1000.0);
        compute_us_last_ = us;
        compute_us_total_ += us;
        if (us > compute_us_max_) compute_us_max_ = us;
        last_frame_id_ = r.frame.frame_id;
        last_detections_ = r.detections.size();
        ++results_;
        RFCAM_LOG(Pipeline, Debug) << "picking: frame " << r.frame.frame_id << ": " << r.detections.size() << " detections in "
                                   << r.compute_ms << " ms";
    }
}

RequestHandler::PosesReply PoseWorker::answer() const {
    std::lock_guard lock(result_mutex_);
    if (result_) return {0, *result_};
    if (!failure_.empty()) return {proto::E_NOT_READY, "picking failed: " + failure_};
    return {proto::E_NOT_READY, "no poses yet: the pose worker is matching its first frame (seconds per frame; STATUS "
                                "picking.results counts the finished ones)"};
}

namespace {

/// STATUS's `picking` object: one list of keys for a running worker and for none.
nlohmann::ordered_json picking_status(bool enabled, nlohmann::ordered_json models, int templates, bool busy,
                                      std::uint64_t results, std::uint64_t failures, std::uint64_t skipped,
                                      std::uint64_t last_frame_id, std::uint64_t last_detections, std::uint64_t last_us,
                                      std::uint64_t total_us, std::uint64_t max_us) {
    using json = nlohmann::ordered_json;
    const std::uint64_t n = results;
    return json{{"enabled", enabled},
                {"models", std::move(models)},
                {"templates", templates},
                {"busy", busy},
                {"results", n},
                {"failures", failures},
                {"frames_skipped", skipped},
                {"last_frame_id", n ? json(last_frame_id) : json(nullptr)},
                {"last_detections", last_detections},
                {"compute_ms",
                 {{"last", static_cast<double>(last_us) / 1000.0},
                  {"mean", n ? static_cast<double>(total_us) / 1000.0 / static_cast<double>(n) : 0.0},
                  {"max", static_cast<double>(max_us) / 1000.0}}}};
}

} // namespace

nlohmann::ordered_json PoseWorker::status() const {
    nlohmann::ordered_json models = nlohmann::ordered_json::array();
    for (const auto& m : models_) models.push_back(m.name);
    return picking_status(true, std::move(models), templates_, busy_, results_, failures_, skipped_, last_frame_id_,
                          last_detections_, compute_us_last_, compute_us_total_, compute_us_max_);
}

nlohmann::ordered_json PoseWorker::status_disabled() {
    return picking_status(false, nlohmann::ordered_json::array(), 0, false, 0, 0, 0, 0, 0, 0, 0, 0);
}

} // namespace rfcam::daemon
