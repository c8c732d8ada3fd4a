// SPDX-License-Identifier: MIT
// Camera backend replaying a directory of frames described by a manifest.
//
// DIR/manifest.toml:
//   fps = 10.0                # pacing of the replay
//   loop = true               # start over after the last frame
//   [[frame]]
//   file = "m1_0000.png"      # relative to DIR
//   slot = 0                  # the pattern the LED controller reported (0 = H, 1 = H-bar)
//   # optional: counter = 17  (MCU frame counter; default: the frame's index)
// Unknown keys, non-finite numbers (nan, inf), fps outside 0.001..1000 and
// non-integer slots or counters are errors naming the key (one line). Frames
// are PNG within the limits of image_io.hpp (JPEG and BMP too where the program
// links rfcam_drivers_io_cv; rfcamd does not, and refuses them in one line). Each frame is loaded once, at open. The replay stands in for the camera
// and for the LED controller's reports (tags()), with exact timestamps.
#pragma once

#include "rfcam/camera/camera.hpp"

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

namespace rfcam::camera {

inline constexpr double kReplayMinFps = 0.001; // a frame every 1000 s: 1e9 / fps ns fits any clock
inline constexpr double kReplayMaxFps = 1000.0;

/// DIR/manifest.toml as read, before any frame is loaded.
struct ReplayManifest {
    double fps = 10.0;
    bool loop = true;
    struct Frame {
        std::string file; // relative to DIR: not empty, no control characters
        std::uint8_t slot = 0;
        std::uint32_t counter = 0;
    };
    std::vector<Frame> frames; // at least one
};
/// Parses manifest text; empty on success, else one line "PATH: key: problem".
std::string parse_replay_manifest(std::string_view text, const std::string& path, ReplayManifest& out);

/// What the LED controller would have reported for one replayed frame.
struct ReplayTag {
    std::uint32_t frame_counter = 0;
    std::uint8_t slot = 0;
    std::uint64_t exposure_start_ns = 0;
};

class ReplayCamera final : public Camera {
public:
    /// Reads DIR/manifest.toml and every frame it names. Null plus `error`
    /// ("DIR/manifest.toml: frame[3].file: ...") when anything is wrong.
    static std::unique_ptr<ReplayCamera> open(const std::string& dir, std::string& error);
    ~ReplayCamera() override;

    int start() override;
    void stop() override;
    int next_frame(CameraFrame& out, int timeout_ms) override;
    void release(const CameraFrame& frame) override;
    [[nodiscard]] std::string describe() const override;
    [[nodiscard]] CameraStats stats() const override;
    [[nodiscard]] const std::string& error() const override { return error_; }

    /// The next report, waiting up to timeout_ms (false on timeout).
    bool next_tag(ReplayTag& out, int timeout_ms);
    [[nodiscard]] int width() const { return width_; }
    [[nodiscard]] int height() const { return height_; }
    [[nodiscard]] double fps() const { return fps_; }

private:
    ReplayCamera() = default;
    void loop();

    std::string dir_;
    double fps_ = 10.0;
    bool loop_ = true;
    int width_ = 0, height_ = 0;
    struct Entry {
        ColorImage image;
        std::uint8_t slot = 0;
        std::uint32_t counter = 0;
    };
    std::vector<Entry> entries_;
    std::thread thread_;
    bool running_ = false;
    bool stop_ = false;
    mutable std::mutex mutex_;
    std::condition_variable cv_;
    std::deque<CameraFrame> ready_;
    std::deque<ReplayTag> tags_;
    std::vector<int> busy_; // per entry: frames handed out and not released
    CameraStats stats_;
    std::string error_;
};

} // namespace rfcam::camera
