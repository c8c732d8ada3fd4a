// SPDX-License-Identifier: MIT
// Camera backend replaying a directory of frames described by a manifest.
#include "rfcam/camera/replay_camera.hpp"

#include "image_io.hpp"
#include "read_file.hpp"
#include "rfcam/camera/clock.hpp"
#include "toml_text.hpp"

#include <pthread.h>
#include <toml++/toml.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <sstream>

namespace rfcam::camera {

std::string parse_replay_manifest(std::string_view text, const std::string& path, ReplayManifest& out) {
    toml::table t;
    if (auto err = parse_toml_text(text, path, t); !err.empty()) return err;
    // Keys are quoted as written: escaped, so every error stays one printable line.
    for (auto&& [k, v] : t) {
        const std::string key(k.str());
        if (key != "fps" && key != "loop" && key != "frame") return path + ": " + printable(key) + ": unknown key";
    }
    ReplayManifest m;
    if (auto v = t["fps"]; v) {
        // toml++ reads nan and inf as floats: refuse them (1e9 / fps paces the loop).
        auto d = v.value<double>();
        if (!v.is_number() || !d || !std::isfinite(*d) || *d <= 0.0 || *d > kReplayMaxFps)
            return path + ": fps: must be a number in (0, 1000]" + (d ? " (got " + toml_float(*d) + ")" : "");
        // 1e-300 passed: 1e9 / fps, the frame period in ns, overflowed the int64 it is cast to.
        if (*d < kReplayMinFps)
            return path + ": fps: must be at least 0.001 (a frame every 1000 s; got " + toml_float(*d) + ")";
        m.fps = *d;
    }
    if (auto v = t["loop"]; v) {
        if (!v.is_boolean()) return path + ": loop: must be true or false";
        m.loop = v.as_boolean()->get();
    }
    const toml::array* frames = t["frame"].as_array();
    if (!frames || frames->empty()) return path + ": frame: at least one [[frame]] is needed";
    for (std::size_t i = 0; i < frames->size(); ++i) {
        const std::string where = path + ": frame[" + std::to_string(i) + "]";
        const toml::table* f = frames->get(i)->as_table();
        if (!f) return where + ": must be a table";
        ReplayManifest::Frame e;
        for (auto&& [k, v] : *f) {
            const std::string key(k.str());
            if (key != "file" && key != "slot" && key != "counter") return where + "." + printable(key) + ": unknown key";
        }
        auto file = (*f)["file"].value<std::string>();
        auto slot = (*f)["slot"].is_integer() ? (*f)["slot"].value<std::int64_t>() : std::nullopt;
        if (!file) return where + ".file: missing";
        // A NUL would cut the path short, a line end would split the errors that name it.
        const bool control = std::any_of(file->begin(), file->end(), [](char c) {
            return static_cast<unsigned char>(c) < 0x20 || c == 0x7f;
        });
        if (file->empty() || control) return where + ".file: must be a file name (not empty, no control characters)";
        if (!slot || (*slot != 0 && *slot != 1)) return where + ".slot: must be 0 (H) or 1 (H-bar)";
        e.file = *file;
        e.slot = static_cast<std::uint8_t>(*slot);
        std::int64_t counter = static_cast<std::int64_t>(i);
        if (auto c = (*f)["counter"]; c) {
            auto v = c.is_integer() ? c.value<std::int64_t>() : std::nullopt;
            if (!v || *v < 0 || *v > static_cast<std::int64_t>(UINT32_MAX))
                return where + ".counter: must be an integer in 0..4294967295 (the MCU frame counter)";
            counter = *v;
        }
        e.counter = static_cast<std::uint32_t>(counter);
        m.frames.push_back(std::move(e));
    }
    out = std::move(m);
    return {};
}

std::unique_ptr<ReplayCamera> ReplayCamera::open(const std::string& dir, std::string& error) {
    const std::string path = dir + "/manifest.toml";
    std::string text;
    if (auto err = read_file_at_most(path, kMaxTomlFileBytes, "a replay manifest", text); !err.empty()) {
        error = err;
        return nullptr;
    }
    ReplayManifest manifest;
    if (auto err = parse_replay_manifest(text, path, manifest); !err.empty()) {
        error = err;
        return nullptr;
    }
    std::unique_ptr<ReplayCamera> cam(new ReplayCamera());
    cam->dir_ = dir;
    cam->fps_ = manifest.fps;
    cam->loop_ = manifest.loop;
    for (std::size_t i = 0; i < manifest.frames.size(); ++i) {
        const ReplayManifest::Frame& f = manifest.frames[i];
        const std::string where = path + ": frame[" + std::to_string(i) + "]";
        Entry e;
        e.slot = f.slot;
        e.counter = f.counter;
        // Within the image limits of image_io.hpp (checked on the header, before decoding).
        if (auto err = load_color_image(dir + "/" + f.file, e.image); !err.empty()) {
            error = where + ".file: " + err;
            return nullptr;
        }
        if (i == 0) {
            cam->width_ = e.image.width;
            cam->height_ = e.image.height;
        } else if (e.image.width != cam->width_ || e.image.height != cam->height_) {
            error = where + ".file: " + printable(f.file) + " is " + std::to_string(e.image.width) + "x" +
                    std::to_string(e.image.height) + ", the first frame is " + std::to_string(cam->width_) + "x" +
                    std::to_string(cam->height_);
            return nullptr;
        }
        cam->entries_.push_back(std::move(e));
    }
    cam->busy_.assign(cam->entries_.size(), 0);
    return cam;
}

ReplayCamera::~ReplayCamera() { stop(); }

int ReplayCamera::start() {
    if (running_) return 0;
    stop_ = false;
    running_ = true;
    thread_ = std::thread([this] { loop(); });
    return 0;
}

void ReplayCamera::stop() {
    if (!running_) return;
    {
        std::lock_guard lock(mutex_);
        stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
    running_ = false;
}

void ReplayCamera::loop() {
    pthread_setname_np(pthread_self(), "rfcam-replay"); // for top -H, perf and gdb
    const auto period = std::chrono::nanoseconds(static_cast<std::int64_t>(1e9 / fps_));
    auto next = std::chrono::steady_clock::now();
    std::uint64_t sequence = 0;
    std::uint32_t lap_offset = 0;
    for (std::size_t i = 0;; ++i) {
        if (i == entries_.size()) {
            if (!loop_) break;
            i = 0;
            lap_offset += static_cast<std::uint32_t>(entries_.size());
        }
        std::unique_lock lock(mutex_);
        if (cv_.wait_until(lock, next, [&] { return stop_; })) return;
        next += period;
        const Entry& e = entries_[i];
        const std::uint64_t now = boottime_ns();
        tags_.push_back({e.counter + lap_offset, e.slot, now});
        if (tags_.size() > 64) tags_.pop_front();
        if (busy_[i] > 0 || ready_.size() >= 4) {
            ++stats_.overruns; // the consumer still holds this frame: skip it, as a sensor would
            ++sequence;
            cv_.notify_all();
            continue;
        }
        CameraFrame f;
        f.image = e.image.view();
        f.sequence = sequence++;
        f.sensor_timestamp_ns = now;
        f.completed_ns = now;
        f.buffer = static_cast<int>(i);
        ++busy_[i];
        ready_.push_back(f);
        ++stats_.frames_completed;
        cv_.notify_all();
    }
}

int ReplayCamera::next_frame(CameraFrame& out, int timeout_ms) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return !ready_.empty() || stop_; })) return 0;
    if (ready_.empty()) return -ENODEV;
    out = ready_.front();
    ready_.pop_front();
    return 1;
}

void ReplayCamera::release(const CameraFrame& frame) {
    std::lock_guard lock(mutex_);
    if (frame.buffer >= 0 && static_cast<std::size_t>(frame.buffer) < busy_.size() && busy_[static_cast<std::size_t>(frame.buffer)] > 0)
        --busy_[static_cast<std::size_t>(frame.buffer)];
}

bool ReplayCamera::next_tag(ReplayTag& out, int timeout_ms) {
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return !tags_.empty() || stop_; })) return false;
    if (tags_.empty()) return false;
    out = tags_.front();
    tags_.pop_front();
    return true;
}

std::string ReplayCamera::describe() const {
    return "replay " + dir_ + " (" + std::to_string(entries_.size()) + " frames, " + std::to_string(width_) + "x" +
           std::to_string(height_) + ")";
}

CameraStats ReplayCamera::stats() const {
    std::lock_guard lock(mutex_);
    return stats_;
}

} // namespace rfcam::camera
