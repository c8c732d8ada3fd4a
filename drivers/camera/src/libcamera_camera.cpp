// SPDX-License-Identifier: MIT
// Camera backend on libcamera (0.0.3 and later).
#include "rfcam/camera/libcamera_camera.hpp"

#include "rfcam/camera/clock.hpp"

#include <libcamera/libcamera.h>

#include <cerrno>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <sys/mman.h>
#include <vector>

namespace rfcam::camera {

namespace lc = libcamera;

struct LibcameraCamera::State {
    std::unique_ptr<lc::CameraManager> manager;
    std::shared_ptr<lc::Camera> camera;
    std::unique_ptr<lc::CameraConfiguration> configuration;
    std::unique_ptr<lc::FrameBufferAllocator> allocator;
    lc::Stream* stream = nullptr;
    std::vector<std::unique_ptr<lc::Request>> requests;
    struct Mapping {
        void* address = MAP_FAILED;
        std::size_t length = 0;
        std::size_t offset = 0; // of the plane inside the mapping
        std::size_t plane_length = 0;
    };
    std::vector<Mapping> mappings; // per request
    std::vector<ColorImage> scratch; // per request (XRGB8888 repacking)
    bool acquired = false;
    bool running = false;
    bool identity_ccm = false; // the camera offered ColourCorrectionMatrix and was given the identity

    std::mutex mutex;
    std::condition_variable completed_cv;
    std::deque<lc::Request*> completed;
    CameraStats stats;

    // libcamera's thread: hand over, never block, never touch the pixels here.
    void on_request_completed(lc::Request* request) {
        {
            std::lock_guard lock(mutex);
            completed.push_back(request);
        }
        completed_cv.notify_one();
    }
};

LibcameraCamera::LibcameraCamera(StreamConfig config) : config_(std::move(config)) {}

LibcameraCamera::~LibcameraCamera() { stop(); }

std::int64_t LibcameraCamera::frame_duration_us(double fps) {
    return fps > 0.0 ? static_cast<std::int64_t>(1e6 / fps + 0.5) : 0;
}

int LibcameraCamera::fail(int err, std::string what) {
    error_ = "libcamera: " + std::move(what);
    return err;
}

int LibcameraCamera::start() {
    if (state_ && state_->running) return 0;
    if (!parse_pixel_layout(config_.pixel_format, layout_))
        return fail(-EINVAL, "pixel format '" + config_.pixel_format + "' is not RGB888 or XRGB8888");
    if (config_.fps <= 0.0) return fail(-EINVAL, "fps must be > 0");
    state_ = std::make_unique<State>();
    State& s = *state_;
    s.manager = std::make_unique<lc::CameraManager>();
    if (int ret = s.manager->start(); ret < 0)
        return fail(ret, std::string("CameraManager::start failed: ") + std::strerror(-ret));
    const auto cameras = s.manager->cameras();
    if (config_.camera_id.empty()) {
        if (cameras.empty())
            return fail(-ENODEV, "no camera found: looked for the first camera, CameraManager lists none "
                                 "(is the sensor connected and its driver loaded? check /dev/media* and "
                                 "`cam --list`)");
        s.camera = cameras.front();
    } else {
        s.camera = s.manager->get(config_.camera_id);
        if (!s.camera) {
            std::string ids;
            for (const auto& c : cameras) ids += (ids.empty() ? "" : ", ") + c->id();
            return fail(-ENODEV, "no camera with id '" + config_.camera_id + "' (CameraManager lists " +
                                     (ids.empty() ? std::string("none") : ids) + ")");
        }
    }
    if (int ret = s.camera->acquire(); ret < 0)
        return fail(ret, "cannot acquire camera " + s.camera->id() + ": " + std::strerror(-ret));
    s.acquired = true;

    s.configuration = s.camera->generateConfiguration({lc::StreamRole::Viewfinder});
    if (!s.configuration || s.configuration->size() != 1)
        return fail(-EINVAL, "camera " + s.camera->id() + " offers no viewfinder stream");
    lc::StreamConfiguration& sc = s.configuration->at(0);
    const lc::PixelFormat wanted = layout_ == PixelLayout::RGB888 ? lc::formats::RGB888 : lc::formats::XRGB8888;
    sc.pixelFormat = wanted;
    sc.size = lc::Size(static_cast<unsigned>(config_.width), static_cast<unsigned>(config_.height));
    sc.bufferCount = static_cast<unsigned>(config_.buffers);
    const auto status = s.configuration->validate();
    if (status == lc::CameraConfiguration::Invalid) return fail(-EINVAL, "stream configuration invalid");
    if (sc.pixelFormat != wanted || sc.size.width != static_cast<unsigned>(config_.width) ||
        sc.size.height != static_cast<unsigned>(config_.height))
        return fail(-EINVAL, "camera adjusted the stream to " + sc.toString() + "; configured " +
                                 std::to_string(config_.width) + "x" + std::to_string(config_.height) + "-" +
                                 config_.pixel_format);
    if (int ret = s.camera->configure(s.configuration.get()); ret < 0)
        return fail(ret, std::string("configure failed: ") + std::strerror(-ret));
    s.stream = sc.stream();

    s.allocator = std::make_unique<lc::FrameBufferAllocator>(s.camera);
    if (int ret = s.allocator->allocate(s.stream); ret < 0)
        return fail(ret, std::string("buffer allocation failed: ") + std::strerror(-ret));
    const auto& buffers = s.allocator->buffers(s.stream);
    s.mappings.resize(buffers.size());
    s.scratch.resize(buffers.size());
    for (std::size_t i = 0; i < buffers.size(); ++i) {
        const lc::FrameBuffer::Plane& plane = buffers[i]->planes().front();
        // Map the whole dmabuf from 0: the plane's offset need not be page aligned.
        const std::size_t length = plane.offset + plane.length;
        void* address = mmap(nullptr, length, PROT_READ, MAP_SHARED, plane.fd.get(), 0);
        if (address == MAP_FAILED) return fail(-errno, std::string("mmap of a frame buffer failed: ") + std::strerror(errno));
        s.mappings[i] = {address, length, plane.offset, plane.length};
        std::unique_ptr<lc::Request> request = s.camera->createRequest(i);
        if (!request) return fail(-ENOMEM, "cannot create a request");
        if (int ret = request->addBuffer(s.stream, buffers[i].get()); ret < 0)
            return fail(ret, std::string("addBuffer failed: ") + std::strerror(-ret));
        s.requests.push_back(std::move(request));
    }
    s.camera->requestCompleted.connect(&s, &State::on_request_completed);

    // Fixed frame duration, manual exposure and gain, no AE/AWB: every
    // request carries them so they hold whatever the pipeline handler does.
    const std::int64_t duration = frame_duration_us(config_.fps);
    lc::ControlList controls(s.camera->controls());
    controls.set(lc::controls::FrameDurationLimits, lc::Span<const std::int64_t, 2>({duration, duration}));
    controls.set(lc::controls::AeEnable, false);
    controls.set(lc::controls::AwbEnable, false);
    controls.set(lc::controls::ExposureTime, static_cast<std::int32_t>(config_.exposure_us));
    controls.set(lc::controls::AnalogueGain, config_.analogue_gain);
    // Temporal denoise would blend each frame into the next (M1 into M2, opposite hues), and spatial denoise
    // and sharpening change the pixel noise the two-shot extractor is given (a calibration's or the pair's
    // own estimate): off wherever the pipeline handler offers them.
    const lc::ControlInfoMap& offered = s.camera->controls();
    if (offered.count(&lc::controls::draft::NoiseReductionMode))
        controls.set(lc::controls::draft::NoiseReductionMode,
                     static_cast<std::int32_t>(lc::controls::draft::NoiseReductionModeOff));
    if (offered.count(&lc::controls::Sharpness)) controls.set(lc::controls::Sharpness, 0.0f);
    // The ISP's colour correction matrix mixes the raw channels with large negative terms (the IMX296
    // tuning's: 2.05 R - 0.75 G - 0.30 B), which amplifies the noise of the light's chroma and correlates
    // it between channels, the very signal of the two-shot method (docs/daemon.md, "The camera's colour
    // processing"): the identity where it can be set. The hues stay the ring's (the colour calibration
    // measures them in whatever RGB the camera gives).
    s.identity_ccm = offered.count(&lc::controls::ColourCorrectionMatrix) != 0;
    if (s.identity_ccm)
        controls.set(lc::controls::ColourCorrectionMatrix,
                     lc::Span<const float, 9>({1.0f, 0.0f, 0.0f, 0.0f, 1.0f, 0.0f, 0.0f, 0.0f, 1.0f}));
    if (int ret = s.camera->start(&controls); ret < 0)
        return fail(ret, std::string("start failed: ") + std::strerror(-ret));
    s.running = true;
    for (auto& r : s.requests) {
        r->controls().set(lc::controls::ExposureTime, static_cast<std::int32_t>(config_.exposure_us));
        r->controls().set(lc::controls::AnalogueGain, config_.analogue_gain);
        if (int ret = s.camera->queueRequest(r.get()); ret < 0)
            return fail(ret, std::string("queueRequest failed: ") + std::strerror(-ret));
    }
    return 0;
}

void LibcameraCamera::stop() {
    if (!state_) return;
    State& s = *state_;
    if (s.running) {
        s.camera->stop();
        s.running = false;
    }
    if (s.camera) s.camera->requestCompleted.disconnect(&s, &State::on_request_completed);
    {
        std::lock_guard lock(s.mutex);
        s.completed.clear();
    }
    for (auto& m : s.mappings)
        if (m.address != MAP_FAILED) munmap(m.address, m.length);
    s.mappings.clear();
    s.requests.clear();
    if (s.allocator && s.stream) s.allocator->free(s.stream);
    s.allocator.reset();
    if (s.acquired) s.camera->release();
    s.acquired = false;
    s.camera.reset();
    if (s.manager) s.manager->stop();
    state_.reset();
}

int LibcameraCamera::next_frame(CameraFrame& out, int timeout_ms) {
    if (!state_ || !state_->running) return -ENODEV;
    State& s = *state_;
    for (;;) {
        lc::Request* request = nullptr;
        {
            std::unique_lock lock(s.mutex);
            if (!s.completed_cv.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                                         [&] { return !s.completed.empty(); }))
                return 0;
            request = s.completed.front();
            s.completed.pop_front();
        }
        const std::size_t index = request->cookie();
        if (request->status() != lc::Request::RequestComplete || index >= s.mappings.size()) {
            ++s.stats.frames_failed;
            if (request->status() == lc::Request::RequestCancelled) return -ECANCELED;
            request->reuse(lc::Request::ReuseBuffers);
            s.camera->queueRequest(request);
            continue;
        }
        const lc::FrameBuffer* buffer = request->buffers().begin()->second;
        const lc::FrameMetadata& meta = buffer->metadata();
        const auto& m = s.mappings[index];
        MappedPlane plane;
        plane.data = static_cast<const std::uint8_t*>(m.address) + m.offset;
        plane.length = meta.planes().empty() ? m.plane_length : meta.planes()[0].bytesused;
        plane.width = config_.width;
        plane.height = config_.height;
        plane.stride = s.configuration->at(0).stride;
        plane.layout = layout_;
        ColorView view;
        if (std::string err = view_frame(plane, s.scratch[index], view); !err.empty()) {
            error_ = "libcamera: frame " + std::to_string(meta.sequence) + ": " + err;
            ++s.stats.frames_failed;
            request->reuse(lc::Request::ReuseBuffers);
            s.camera->queueRequest(request);
            continue;
        }
        out.image = view;
        out.sequence = meta.sequence;
        const auto ts = request->metadata().get(lc::controls::SensorTimestamp);
        out.sensor_timestamp_ns = ts ? static_cast<std::uint64_t>(*ts) : meta.timestamp;
        out.completed_ns = boottime_ns();
        out.buffer = static_cast<int>(index);
        // The matrix the ISP applied: the identity where the camera took it, its own where it did not
        // (the daemon then takes it out of the frame, docs/daemon.md "The camera's colour processing").
        out.has_colour_matrix = false;
        if (const auto ccm = request->metadata().get(lc::controls::ColourCorrectionMatrix)) {
            for (std::size_t i = 0; i < 9 && i < ccm->size(); ++i) out.colour_matrix[i] = (*ccm)[i];
            out.has_colour_matrix = ccm->size() == 9;
        }
        ++s.stats.frames_completed;
        return 1;
    }
}

void LibcameraCamera::release(const CameraFrame& frame) {
    if (!state_ || !state_->running) return;
    State& s = *state_;
    if (frame.buffer < 0 || static_cast<std::size_t>(frame.buffer) >= s.requests.size()) return;
    lc::Request* request = s.requests[static_cast<std::size_t>(frame.buffer)].get();
    request->reuse(lc::Request::ReuseBuffers);
    request->controls().set(lc::controls::ExposureTime, static_cast<std::int32_t>(config_.exposure_us));
    request->controls().set(lc::controls::AnalogueGain, config_.analogue_gain);
    s.camera->queueRequest(request);
}

std::string LibcameraCamera::describe() const {
    std::string id = state_ && state_->camera ? state_->camera->id() : (config_.camera_id.empty() ? "(first camera)" : config_.camera_id);
    std::string d = "libcamera " + id + " " + std::to_string(config_.width) + "x" + std::to_string(config_.height) + " " +
                    config_.pixel_format;
    if (state_ && state_->running)
        d += state_->identity_ccm ? ", colour matrix identity" : ", the ISP's colour matrix (ColourCorrectionMatrix not offered)";
    return d;
}

CameraStats LibcameraCamera::stats() const { return state_ ? state_->stats : CameraStats{}; }

} // namespace rfcam::camera
