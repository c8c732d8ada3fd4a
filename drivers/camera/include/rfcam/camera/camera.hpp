// SPDX-License-Identifier: MIT
// The camera interface every backend implements (libcamera, virtual rig, replay).
//
// A camera hands out completed frames one at a time; the caller gives each
// back with release() when it is done with the pixels, so the backend can
// recycle the buffer (a libcamera request, a rig render target). The camera
// knows nothing of patterns: which LED pattern lit a frame is what the LED
// controller reports, matched to the frame by the pairing stage.
#pragma once

#include "rfcam/pipeline/image.hpp"

#include <array>
#include <cstdint>
#include <string>

namespace rfcam::camera {

struct CameraFrame {
    ColorView image;                  // valid until release()
    std::uint64_t sequence = 0;       // sensor frame sequence; a gap = frames the sensor lost
    std::uint64_t sensor_timestamp_ns = 0; // CLOCK_BOOTTIME, start of exposure (SensorTimestamp)
    std::uint64_t completed_ns = 0;   // CLOCK_BOOTTIME, when the backend completed the frame
    int buffer = -1;                  // the backend's buffer index, for release()
    /// The colour matrix the ISP applied to this frame (row-major), where the
    /// backend reports one (libcamera: the request's ColourCorrectionMatrix
    /// metadata); the virtual rig and the replay report none.
    bool has_colour_matrix = false;
    std::array<float, 9> colour_matrix{1, 0, 0, 0, 1, 0, 0, 0, 1};
};

/// What the stream should be; each backend checks what it supports.
struct StreamConfig {
    std::string camera_id;      // libcamera: camera id; empty = the first camera
    int width = 640;
    int height = 480;
    double fps = 15.0;          // fixed frame rate (FrameDurationLimits min = max)
    std::int64_t exposure_us = 10000;
    float analogue_gain = 1.0f;
    std::string pixel_format = "RGB888"; // RGB888 or XRGB8888
    int buffers = 4;            // requests/buffers in flight
};

struct CameraStats {
    std::uint64_t frames_completed = 0; // handed out by next_frame()
    std::uint64_t frames_failed = 0;    // completed with an error or cancelled
    std::uint64_t overruns = 0;         // no free buffer when the sensor delivered a frame
};

class Camera {
public:
    virtual ~Camera() = default;
    /// Starts streaming. 0, or a negative errno with error() saying what failed.
    virtual int start() = 0;
    /// Stops streaming; frames not yet released stay valid until released.
    virtual void stop() = 0;
    /// Waits up to timeout_ms for the next completed frame: 1 (out filled),
    /// 0 (timeout) or a negative errno.
    virtual int next_frame(CameraFrame& out, int timeout_ms) = 0;
    /// Gives a frame's buffer back to the backend.
    virtual void release(const CameraFrame& frame) = 0;
    /// A one-line description ("libcamera /base/soc/... 640x480 RGB888").
    [[nodiscard]] virtual std::string describe() const = 0;
    [[nodiscard]] virtual CameraStats stats() const = 0;
    [[nodiscard]] virtual const std::string& error() const = 0;
};

} // namespace rfcam::camera
