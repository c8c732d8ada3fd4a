// SPDX-License-Identifier: MIT
// rfcamd's configuration (TOML), validated at start: every key is known, every value in range.
//
// Errors are one line, "FILE: section.key: problem (got VALUE)", so a wrong
// setting is found without reading code. docs/daemon.md lists every key.
#pragma once

#include "rfcam/camera/virtual_rig_camera.hpp"
#include "rig_file.hpp"

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace rfcam::pose {
struct PartModel; // rfcam/pose/model.hpp
}

namespace rfcam::calib {
struct CalibrationData;
}

namespace rfcam::daemon {

struct CameraSettings {
    std::string backend = "virtual-rig"; // "libcamera", "virtual-rig", "replay"
    std::string id;                      // libcamera camera id; empty: the first
    int width = 640;
    int height = 480;
    double fps = 15.0;
    std::int64_t exposure_us = 0; // 0: the virtual rig's auto exposure (libcamera needs a value)
    double analogue_gain = 1.0;
    std::string pixel_format = "RGB888";
    int buffers = 4;
    std::string replay_dir; // replay: folder with manifest.toml
    /// A camera that reports a colour matrix other than the identity in its
    /// frames' metadata gets it taken out before the pipeline; the frames'
    /// tone curve ("srgb", "gamma" with `gamma`, "linear") is needed for it.
    bool unmix_colour = true;
    std::string tone = "srgb";
    double gamma = 2.2;
};

struct VirtualRigSettings {
    std::string scene = "bin";
    std::uint64_t seed = 1;
    bool noise = true;
    /// The sensor's colour filters and ISP colour processing (sim::apply_isp_colour(): none, imx296,
    /// imx296-identity, imx296-filters); the camera reports the matrix in each frame.
    std::string isp = "none";
    camera::RigFaults faults;
    std::string truth_log;
};

struct LedSettings {
    std::string link = "virtual"; // "serial", "virtual" (the virtual rig's MCU), "replay" (the manifest), "none"
    std::string device = "/dev/ttyACM0";
    std::uint32_t baud = 115200;
    std::uint32_t flash_delay_us = 300;
    std::uint32_t flash_window_us = 0; // 0: exposure - 2 * flash_delay
    std::uint32_t host_timeout_ms = 2000;
    std::string select = "alternate"; // "alternate" (MCU toggles) or "gpio" (daemon drives the select line)
};

struct GpioSettings {
    std::string backend = "none"; // "gpiod", "sim", "none"
    std::string chip = "gpiochip0";
    int pattern_select_line = -1; // output to the MCU's pattern-select input; -1 none
    int strobe_line = -1;         // input from the sensor's strobe/VSYNC; -1 none
};

struct PairingSettings {
    std::int64_t tolerance_us = 2000;        // |report exposure start + offset - SensorTimestamp|
    std::int64_t timestamp_offset_us = 0;    // SensorTimestamp minus the MCU's exposure start
    int report_wait_ms = 200;                // how long a frame may wait for its report
    double max_gap_frames = 1.5;             // partner at most this many frame periods older
};

struct PipelineSettings {
    int threads = 2;
    bool confidence = true;
    std::string isa = "auto";
    /// Where neither the calibration nor the rig file gives a noise curve:
    /// estimate it from the first frame pair (estimate_noise_curve()) instead
    /// of assuming the default sensor's.
    bool estimate_noise = true;
    /// > 1: each published frame is extracted from the mean of this many
    /// pairs (PairAverage): the noise falls by its square root, at 1/K of the
    /// frame rate, for still scenes (a bin between picks). A pair that
    /// differs from the mean beyond its noise (PairAverage::moved()) begins
    /// the average again.
    int average_pairs = 1;
};

struct ServerSettings {
    std::string bind = "127.0.0.1";
    int port = 7878;
    int max_clients = 64;
    std::uint32_t max_request_bytes = 4096;
    int idle_timeout_ms = 30000;
    int send_timeout_ms = 10000;
    std::string token; // non-empty: HELLO with this token first
};

/// The HTTP live view and metrics (docs/http.md).
struct HttpSettings {
    bool enabled = true;
    bool configured = false;           // the file has an [http] table (a port in use is then a start error)
    std::string bind = "127.0.0.1";    // like server.bind: loopback unless set otherwise
    int port = 8080;                   // 0: any free port
    std::string token;                 // non-empty: "Authorization: Bearer TOKEN" or Basic with password TOKEN
    int max_connections = 16;          // more are refused (closed at accept)
    std::uint32_t max_header_bytes = 8192; // request line + headers; larger: 431, closed
    int timeout_s = 10;                // no progress (request or send) for this long: closed
    int jpeg_quality = 85;             // live view JPEG quality (4:4:4, so thin colored edges keep their hue)
};

struct HealthSettings {
    int log_interval_s = 30; // 0: never log the counters
    // Unhealthy (exit for a restart) after this many frame periods of running time with
    // nothing published, recovery attempts or not; 0: never (docs/daemon.md, "Recovery").
    int stall_frames = 90;
};

struct ConsoleSettings {
    std::string device;         // tty of the serial console (e.g. /dev/ttyGS0); empty: no console
    std::uint32_t baud = 115200; // ignored by ptys and USB gadget serial
    bool echo = false;          // echo typed bytes (terminals without local echo)
};

struct CalibrationSettings {
    std::string file; // calibration TOML: loaded at start when present, written by `calibrate`; empty: none
};

/// Bin picking on the daemon's edge frames (docs/picking.md, "In the daemon"): a pose
/// worker thread matches the newest frame whenever it is idle; GET_POSES reads the result.
struct PickingSettings {
    bool enabled = false;
    std::vector<std::string> models; // as `rfcam pick --model`: built-in names or model files (relative: to the config file)
    double focal_px = 0.0;           // 0: the virtual rig's camera for the frame size (1.1 x diagonal / 1.25)
    bool directed = true;            // the LED side of each edge; false: plain FDCM
    bool shading = true;             // the light on a part's faces (M1's brightness) chooses between poses of one outline
    std::vector<double> depths_mm{450.0, 475.0, 500.0}; // template depths
    int tilt_steps = 5;              // template tilts per axis (templates = depths x tilt_steps^2 per model)
    int max_candidates = 60;         // hypotheses refined per frame
    int max_detections = 40;
    double floor_depth_mm = 0.0;     // the bin's floor along the optical axis (camera looking down at it); 0: not known
    int nice = 10;                   // the worker thread's nice value: capture and extraction come first
};

struct DaemonConfig {
    std::string source;   // the file it came from
    std::string base_dir; // relative paths resolve against it
    CameraSettings camera;
    std::string rig_file = "rig-8.toml";
    RigFile rig;          // loaded from rig_file
    VirtualRigSettings virtual_rig;
    LedSettings led;
    GpioSettings gpio;
    PairingSettings pairing;
    PipelineSettings pipeline;
    ServerSettings server;
    HttpSettings http;
    HealthSettings health;
    ConsoleSettings console;
    CalibrationSettings calibration;
    PickingSettings picking;
    /// picking.models loaded (load_picking_models(); check_startup() calls it); null until then.
    std::shared_ptr<const std::vector<pose::PartModel>> picking_models;
    /// The sensor noise the two-shot extractor is given (docs/daemon.md,
    /// "Noise curve"): the calibration file's [noise], else the rig file's,
    /// else NoiseCurve::default_sensor(). Set by select_noise_curve().
    NoiseCurve noise;
    std::string noise_source;  // one line for the log: which curve, from where
    std::string noise_warning; // non-empty: the calibration file has no [noise] (logged as a warning)
    /// Which file gave `noise`; Default: neither, noise is NoiseCurve::default_sensor() (rfcamd then
    /// estimates it from the first pair, pipeline.estimate_noise).
    enum class NoiseOrigin { Calibration, Rig, Default };
    NoiseOrigin noise_origin = NoiseOrigin::Default;
    [[nodiscard]] bool noise_is_default() const { return noise_origin == NoiseOrigin::Default; }
    std::string log_level = "info";
    std::vector<std::pair<std::string, std::string>> log_categories; // category -> level
};

/// Parses and validates configuration text. `base_dir` resolves relative
/// paths (rig file, replay folder). Empty on success, else one line naming
/// the key.
std::string parse_daemon_config(std::string_view text, const std::string& source, const std::string& base_dir,
                                DaemonConfig& out);
/// Reads, parses and validates a configuration file (and the rig file it
/// names), then select_noise_curve().
std::string load_daemon_config(const std::string& path, DaemonConfig& out);
/// Fills config.noise, noise_source and noise_warning from calibration.file
/// (when it exists; read in full, so any error in it is one, e.g.
/// "CONFIG: calibration.file: FILE: noise.level: noise curve: levels must
/// strictly increase (line 90)"), else from the rig file's [noise], else the
/// default sensor's. Empty on success.
std::string select_noise_curve(DaemonConfig& config);
/// What a calibration gives the two-shot extractor (select_noise_curve() at
/// start; rfcamd again when `calibrate` succeeds): its noise curve (else the
/// rig file's or the default sensor's, with a warning), the ring chroma of its
/// saturation (the rig file's `ring_chroma` where given), and the log line.
struct NoiseChoice {
    NoiseCurve noise;
    float ring_chroma = 1.0f;
    DaemonConfig::NoiseOrigin origin = DaemonConfig::NoiseOrigin::Default;
    std::string source, warning;
};
NoiseChoice noise_from_calibration(const DaemonConfig& config, const calib::CalibrationData& data);
/// "11 levels 2..250, analog gain 1" for the log.
std::string describe_curve(const NoiseCurve& curve);
/// The log's words for a noise curve from `origin` (`measured`: the calibration's date).
std::string describe_noise_source(const DaemonConfig& config, DaemonConfig::NoiseOrigin origin, const NoiseCurve& noise,
                                  const std::string& measured);
/// Every check Daemon::start makes that depends on the configuration and its
/// files alone, without opening a device: the extractor, the virtual rig
/// (scene, auto exposure against camera.fps) or the replay manifest and its
/// frames, the LED controller's timing against the MCU's SET_TIMING ranges,
/// and the calibration file's MCU duty table. `rfcamd --check` and rfcamd's
/// start run it after load_daemon_config(); an error is one line naming the
/// file and the key ("CONFIG: camera.replay_dir: DIR/manifest.toml: fps:
/// ..."), and rfcamd exits 2. Empty on success.
std::string check_startup(DaemonConfig& config);
/// Loads picking.models into config.picking_models (when picking is enabled):
/// built-in models by name, model files read and checked. An error is one
/// line, "CONFIG: picking.models: FILE: problem". Empty on success.
std::string load_picking_models(DaemonConfig& config);

} // namespace rfcam::daemon
