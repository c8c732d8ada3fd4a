// SPDX-License-Identifier: MIT
// Camera backend on libcamera: fixed frame duration, manual exposure and gain, recycled requests.
//
// Written against Debian 12's libcamera 0.0.3 and kept to API that later
// releases still have (CameraManager, generateConfiguration, FrameBufferAllocator,
// Request::reuse, requestCompleted, controls::SensorTimestamp). The
// completion callback runs on libcamera's thread and only queues the
// request; next_frame() maps it and release() requeues it.
#pragma once

#include "rfcam/camera/camera.hpp"
#include "rfcam/camera/frame_format.hpp"

#include <memory>

namespace rfcam::camera {

class LibcameraCamera final : public Camera {
public:
    explicit LibcameraCamera(StreamConfig config);
    ~LibcameraCamera() override;
    LibcameraCamera(const LibcameraCamera&) = delete;
    LibcameraCamera& operator=(const LibcameraCamera&) = delete;

    /// Starts the camera manager, finds the camera (config.camera_id or the
    /// first), configures the stream, allocates and maps buffers, queues
    /// every request. With no camera: -ENODEV and an error naming what it
    /// looked for.
    int start() override;
    void stop() override;
    int next_frame(CameraFrame& out, int timeout_ms) override;
    void release(const CameraFrame& frame) override;
    [[nodiscard]] std::string describe() const override;
    [[nodiscard]] CameraStats stats() const override;
    [[nodiscard]] const std::string& error() const override { return error_; }

    /// Frame duration (us) for a rate: FrameDurationLimits gets {d, d}.
    static std::int64_t frame_duration_us(double fps);

private:
    struct State; // libcamera objects, kept out of this header
    int fail(int err, std::string what);

    StreamConfig config_;
    PixelLayout layout_ = PixelLayout::RGB888;
    std::unique_ptr<State> state_;
    std::string error_;
};

} // namespace rfcam::camera
