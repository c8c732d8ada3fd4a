// SPDX-License-Identifier: MIT
// rfcamd's configuration: TOML parsing with a check of every key and value.
#include "config.hpp"

#include "log.hpp"
#include "picking.hpp"
#include "read_file.hpp"

#include "calibration_file.hpp"
#include "rfcam/camera/replay_camera.hpp"
#include "rfcam/camera/virtual_rig_camera.hpp"
#include "rfcam/pipeline/average.hpp"
#include "rfcam/pipeline/fast.hpp"
#include "rfcam/rig/scene.hpp"
#include "toml_text.hpp"

#include <core/rfc_core.h>

#include <toml++/toml.h>

#include <arpa/inet.h>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <unistd.h>

namespace rfcam::daemon {

namespace {

// Reads one table, remembering which keys were used so unknown ones are errors.
class Section {
public:
    Section(const toml::table* t, std::string name, std::string& error) : t_(t), name_(std::move(name)), error_(error) {}

    bool ok() const { return error_.empty(); }
    std::string key(std::string_view k) const { return name_.empty() ? std::string(k) : name_ + "." + std::string(k); }
    // What the file says (a key, a string value) is quoted in errors: escaped,
    // so the error stays one printable line whatever the bytes.
    void fail(std::string_view k, const std::string& problem) {
        if (error_.empty()) error_ = printable(key(k) + ": " + problem);
    }
    const toml::node* get(std::string_view k) {
        used_.insert(std::string(k));
        return t_ ? t_->get(k) : nullptr;
    }

    void str(std::string_view k, std::string& out, std::initializer_list<std::string_view> allowed = {}) {
        const toml::node* n = get(k);
        if (!n) return;
        auto v = n->value<std::string>();
        if (!n->is_string() || !v) return fail(k, "must be a string");
        if (allowed.size()) {
            bool found = false;
            std::string list;
            for (auto a : allowed) {
                found |= a == *v;
                list += (list.empty() ? "" : ", ") + std::string("\"") + std::string(a) + "\"";
            }
            if (!found) return fail(k, "must be one of " + list + " (got \"" + *v + "\")");
        }
        out = *v;
    }
    template <class I> void integer(std::string_view k, I& out, std::int64_t lo, std::int64_t hi) {
        const toml::node* n = get(k);
        if (!n) return;
        if (!n->is_integer()) return fail(k, "must be an integer");
        const std::int64_t v = n->as_integer()->get();
        if (v < lo || v > hi)
            return fail(k, "must be in " + std::to_string(lo) + ".." + std::to_string(hi) + " (got " + std::to_string(v) + ")");
        out = static_cast<I>(v);
    }
    void number(std::string_view k, double& out, double lo, double hi, bool lo_open = false) {
        const toml::node* n = get(k);
        if (!n) return;
        if (!n->is_number()) return fail(k, "must be a number");
        const double v = n->is_integer() ? static_cast<double>(n->as_integer()->get()) : n->as_floating_point()->get();
        std::ostringstream s;
        s << v;
        if (!std::isfinite(v) || v > hi || (lo_open ? v <= lo : v < lo)) {
            std::ostringstream r;
            r << "must be in " << (lo_open ? "(" : "[") << lo << ", " << hi << "] (got " << s.str() << ")";
            return fail(k, r.str());
        }
        out = v;
    }
    void boolean(std::string_view k, bool& out) {
        const toml::node* n = get(k);
        if (!n) return;
        if (!n->is_boolean()) return fail(k, "must be true or false");
        out = n->as_boolean()->get();
    }
    const toml::table* table(std::string_view k) {
        const toml::node* n = get(k);
        if (!n) return nullptr;
        if (!n->is_table()) {
            fail(k, "must be a table");
            return nullptr;
        }
        return n->as_table();
    }
    void finish() {
        if (!t_ || !error_.empty()) return;
        for (auto&& [k, v] : *t_)
            if (!used_.count(std::string(k.str()))) {
                error_ = printable(key(k.str()) + ": unknown key");
                return;
            }
    }

private:
    const toml::table* t_;
    std::string name_;
    std::string& error_;
    std::set<std::string> used_;
};

std::string resolve(const std::string& base, const std::string& p) {
    if (p.empty() || p[0] == '/' || base.empty()) return p;
    return base + "/" + p;
}

} // namespace

std::string describe_curve(const NoiseCurve& c) {
    char b[128];
    std::snprintf(b, sizeof b, "%zu levels %.0f..%.0f, analog gain %g", c.level.size(),
                  c.level.empty() ? 0.0 : static_cast<double>(c.level.front()),
                  c.level.empty() ? 0.0 : static_cast<double>(c.level.back()), c.analog_gain);
    return b;
}

std::string parse_daemon_config(std::string_view text, const std::string& source, const std::string& base_dir,
                                DaemonConfig& out) {
    toml::table root;
    if (auto err = parse_toml_text(text, source, root); !err.empty()) return err;
    DaemonConfig c;
    c.source = source;
    c.base_dir = base_dir;
    std::string err;
    Section top(&root, "", err);
    {
        Section s(top.table("camera"), "camera", err);
        s.str("backend", c.camera.backend, {"libcamera", "virtual-rig", "replay"});
        s.str("id", c.camera.id);
        s.integer("width", c.camera.width, 16, 4096);
        s.integer("height", c.camera.height, 16, 4096);
        // 0.1 fps: the MCU's longest frame period (10 s, SET_TIMING); the daemon derives periods from it.
        s.number("fps", c.camera.fps, 0.1, 120.0);
        s.integer("exposure_us", c.camera.exposure_us, 0, 1'000'000);
        s.number("analogue_gain", c.camera.analogue_gain, 1.0, 64.0);
        s.str("pixel_format", c.camera.pixel_format, {"RGB888", "XRGB8888"});
        s.integer("buffers", c.camera.buffers, 2, 32);
        s.str("replay_dir", c.camera.replay_dir);
        s.boolean("unmix_colour", c.camera.unmix_colour);
        s.str("tone", c.camera.tone, {"srgb", "gamma", "linear"});
        s.number("gamma", c.camera.gamma, 0.1, 10.0);
        s.finish();
        if (err.empty() && c.camera.backend == "replay" && c.camera.replay_dir.empty())
            s.fail("replay_dir", "must be set when backend = \"replay\"");
        if (err.empty() && c.camera.backend == "libcamera" && c.camera.exposure_us == 0)
            s.fail("exposure_us", "must be set (> 0) for the libcamera backend");
        if (err.empty() && c.camera.exposure_us > 0 && static_cast<double>(c.camera.exposure_us) * c.camera.fps >= 1e6)
            s.fail("exposure_us", "is longer than a frame at camera.fps (got " + std::to_string(c.camera.exposure_us) + ")");
        c.camera.replay_dir = resolve(base_dir, c.camera.replay_dir);
    }
    {
        Section s(top.table("rig"), "rig", err);
        s.str("file", c.rig_file);
        s.finish();
    }
    {
        Section s(top.table("virtual_rig"), "virtual_rig", err);
        s.str("scene", c.virtual_rig.scene);
        if (err.empty() && !sim::is_scene_name(c.virtual_rig.scene)) {
            sim::Scene unused;
            sim::SceneRequest req;
            req.name = c.virtual_rig.scene;
            s.fail("scene", sim::make_scene(req, unused)); // "unknown scene 'x' (bin, ...)"
        }
        s.integer("seed", c.virtual_rig.seed, 0, INT64_MAX);
        s.boolean("noise", c.virtual_rig.noise);
        s.str("isp", c.virtual_rig.isp, {"none", "imx296", "imx296-identity", "imx296-filters"});
        s.str("truth_log", c.virtual_rig.truth_log);
        {
            Section f(s.table("faults"), "virtual_rig.faults", err);
            f.integer("drop_every", c.virtual_rig.faults.drop_every, 0, 1'000'000);
            f.integer("wrong_pattern_every", c.virtual_rig.faults.wrong_pattern_every, 0, 1'000'000);
            f.integer("jitter_every", c.virtual_rig.faults.jitter_every, 0, 1'000'000);
            f.integer("jitter_us", c.virtual_rig.faults.jitter_us, -1'000'000, 1'000'000);
            if (const toml::node* n = f.get("mcu_reset_at")) {
                const toml::array* a = n->as_array();
                if (!a) f.fail("mcu_reset_at", "must be an array of sensor frame numbers");
                else
                    for (std::size_t i = 0; i < a->size(); ++i) {
                        // as_integer() only: value<int64_t>() would convert a float element (UB out of range).
                        const toml::value<std::int64_t>* v = a->get(i)->as_integer();
                        if (!v || v->get() < 0) {
                            f.fail("mcu_reset_at", "element " + std::to_string(i) + " must be an integer >= 0");
                            break;
                        }
                        c.virtual_rig.faults.mcu_reset_at.push_back(static_cast<std::uint64_t>(v->get()));
                    }
            }
            f.finish();
        }
        s.finish();
        c.virtual_rig.truth_log = resolve(base_dir, c.virtual_rig.truth_log);
    }
    {
        Section s(top.table("led"), "led", err);
        s.str("link", c.led.link, {"serial", "virtual", "replay", "none"});
        s.str("device", c.led.device);
        s.integer("baud", c.led.baud, 1200, 4'000'000);
        s.integer("flash_delay_us", c.led.flash_delay_us, 0, 100'000);
        s.integer("flash_window_us", c.led.flash_window_us, 0, 1'000'000);
        s.integer("host_timeout_ms", c.led.host_timeout_ms, 100, 60'000);
        s.str("select", c.led.select, {"alternate", "gpio"});
        s.finish();
    }
    {
        Section s(top.table("gpio"), "gpio", err);
        s.str("backend", c.gpio.backend, {"gpiod", "sim", "none"});
        s.str("chip", c.gpio.chip);
        s.integer("pattern_select_line", c.gpio.pattern_select_line, -1, 1023);
        s.integer("strobe_line", c.gpio.strobe_line, -1, 1023);
        s.finish();
        if (err.empty() && c.led.select == "gpio" && (c.gpio.backend == "none" || c.gpio.pattern_select_line < 0))
            s.fail("pattern_select_line", "must be set (with gpio.backend) when led.select = \"gpio\"");
    }
    {
        Section s(top.table("pairing"), "pairing", err);
        s.integer("tolerance_us", c.pairing.tolerance_us, 1, 1'000'000);
        s.integer("timestamp_offset_us", c.pairing.timestamp_offset_us, -1'000'000, 1'000'000);
        s.integer("report_wait_ms", c.pairing.report_wait_ms, 1, 5000);
        s.number("max_gap_frames", c.pairing.max_gap_frames, 1.0, 16.0);
        s.finish();
    }
    {
        Section s(top.table("pipeline"), "pipeline", err);
        s.integer("threads", c.pipeline.threads, 1, 64);
        s.boolean("confidence", c.pipeline.confidence);
        s.str("isa", c.pipeline.isa, {"auto", "avx512", "avx2", "neon", "scalar"});
        s.boolean("estimate_noise", c.pipeline.estimate_noise);
        s.integer("average_pairs", c.pipeline.average_pairs, 1, PairAverage::kMaxPairs);
        s.finish();
    }
    {
        Section s(top.table("server"), "server", err);
        s.str("bind", c.server.bind);
        s.integer("port", c.server.port, 0, 65535);
        s.integer("max_clients", c.server.max_clients, 1, 4096);
        s.integer("max_request_bytes", c.server.max_request_bytes, 64, 1 << 20);
        s.integer("idle_timeout_ms", c.server.idle_timeout_ms, 100, 86'400'000);
        s.integer("send_timeout_ms", c.server.send_timeout_ms, 100, 600'000);
        s.str("token", c.server.token);
        s.finish();
        in_addr a{};
        if (err.empty() && inet_pton(AF_INET, c.server.bind.c_str(), &a) != 1)
            s.fail("bind", "must be an IPv4 address such as \"127.0.0.1\" or \"0.0.0.0\" (got \"" + c.server.bind + "\")");
    }
    {
        const toml::table* t = top.table("http");
        c.http.configured = t != nullptr;
        Section s(t, "http", err);
        s.boolean("enabled", c.http.enabled);
        s.str("bind", c.http.bind);
        s.integer("port", c.http.port, 0, 65535);
        s.str("token", c.http.token);
        s.integer("max_connections", c.http.max_connections, 1, 1024);
        s.integer("max_header_bytes", c.http.max_header_bytes, 1024, 65536);
        s.integer("timeout_s", c.http.timeout_s, 1, 600);
        s.integer("jpeg_quality", c.http.jpeg_quality, 10, 100);
        s.finish();
        in_addr a{};
        if (err.empty() && inet_pton(AF_INET, c.http.bind.c_str(), &a) != 1)
            s.fail("bind", "must be an IPv4 address such as \"127.0.0.1\" or \"0.0.0.0\" (got \"" + c.http.bind + "\")");
        if (err.empty() && c.http.enabled && c.http.port != 0 && c.http.port == c.server.port && c.http.bind == c.server.bind)
            s.fail("port", "is server.port (" + std::to_string(c.server.port) + ") on the same address");
        for (char ch : c.http.token)
            if (err.empty() && (static_cast<unsigned char>(ch) <= 0x20 || static_cast<unsigned char>(ch) >= 0x7f))
                s.fail("token", "must be printable ASCII without spaces");
    }
    {
        Section s(top.table("health"), "health", err);
        s.integer("log_interval_s", c.health.log_interval_s, 0, 86400);
        s.integer("stall_frames", c.health.stall_frames, 0, 1'000'000); // docs/daemon.md, "Recovery"
        s.finish();
    }
    {
        Section s(top.table("console"), "console", err);
        s.str("device", c.console.device);
        s.integer("baud", c.console.baud, 1200, 4'000'000);
        s.boolean("echo", c.console.echo);
        s.finish();
        if (err.empty() && !c.console.device.empty() && c.console.device[0] != '/')
            s.fail("device", "must be an absolute tty path such as \"/dev/ttyGS0\" (got \"" + c.console.device + "\")");
    }
    {
        Section s(top.table("calibration"), "calibration", err);
        s.str("file", c.calibration.file);
        s.finish();
        c.calibration.file = resolve(base_dir, c.calibration.file);
    }
    {
        Section s(top.table("picking"), "picking", err);
        s.boolean("enabled", c.picking.enabled);
        if (const toml::node* n = s.get("models")) {
            const toml::array* a = n->as_array();
            if (!a) s.fail("models", "must be an array of model names, e.g. [\"flange-shaft\"]");
            else
                for (std::size_t i = 0; i < a->size() && err.empty(); ++i) {
                    auto v = a->get(i)->value<std::string>();
                    if (!a->get(i)->is_string() || !v || v->empty()) {
                        s.fail("models", "element " + std::to_string(i) + " must be a model name or a model file");
                        break;
                    }
                    if (!pose::find_builtin_model(*v) && !picking::is_model_file(*v)) {
                        s.fail("models", "unknown model '" + *v + "' (" + picking::builtin_model_names() + ", or a model file)");
                        break;
                    }
                    c.picking.models.push_back(*v);
                }
        }
        s.number("focal_px", c.picking.focal_px, 0.0, 100000.0);
        s.boolean("directed", c.picking.directed);
        s.boolean("shading", c.picking.shading);
        if (const toml::node* n = s.get("depths_mm")) {
            const toml::array* a = n->as_array();
            if (!a || a->empty()) s.fail("depths_mm", "must be a non-empty array of depths in mm");
            else {
                c.picking.depths_mm.clear();
                for (std::size_t i = 0; i < a->size() && err.empty(); ++i) {
                    const toml::node* e = a->get(i);
                    const double v = e->is_integer()          ? static_cast<double>(e->as_integer()->get())
                                     : e->is_floating_point() ? e->as_floating_point()->get()
                                                              : -1.0;
                    if (!std::isfinite(v) || v < 50.0 || v > 10000.0) {
                        std::ostringstream r;
                        r << "element " << i << " must be a number in [50, 10000] mm";
                        if (e->is_number()) r << " (got " << v << ")";
                        s.fail("depths_mm", r.str());
                        break;
                    }
                    c.picking.depths_mm.push_back(v);
                }
            }
        }
        s.integer("tilt_steps", c.picking.tilt_steps, 1, 9);
        s.integer("max_candidates", c.picking.max_candidates, 1, 1000);
        s.integer("max_detections", c.picking.max_detections, 1, 1000);
        s.number("floor_depth_mm", c.picking.floor_depth_mm, 0.0, 10000.0);
        s.integer("nice", c.picking.nice, 0, 19);
        s.finish();
        if (err.empty() && c.picking.enabled && c.picking.models.empty())
            s.fail("models", "must name at least one model when picking.enabled = true (" + picking::builtin_model_names() +
                                 ", or a model file)");
        if (err.empty() && c.picking.focal_px != 0.0 && c.picking.focal_px < 10.0) {
            std::ostringstream r;
            r << "must be 0 (the virtual rig's camera) or at least 10 px (got " << c.picking.focal_px << ")";
            s.fail("focal_px", r.str());
        }
        if (err.empty() && c.picking.floor_depth_mm != 0.0 && c.picking.floor_depth_mm < 50.0) {
            std::ostringstream r;
            r << "must be 0 (not known) or at least 50 mm (got " << c.picking.floor_depth_mm << ")";
            s.fail("floor_depth_mm", r.str());
        }
    }
    {
        Section s(top.table("log"), "log", err);
        s.str("level", c.log_level, {"debug", "info", "warn", "error", "off"});
        if (const toml::table* cats = s.table("categories")) {
            for (auto&& [k, v] : *cats) {
                LogCategory cat;
                LogLevel lvl;
                const std::string name(k.str());
                auto val = v.value<std::string>();
                if (!parse_log_category(name, cat)) {
                    s.fail("categories." + name, "unknown log category");
                    break;
                }
                if (!v.is_string() || !val || !parse_log_level(*val, lvl)) {
                    s.fail("categories." + name, "must be \"debug\", \"info\", \"warn\", \"error\" or \"off\"");
                    break;
                }
                c.log_categories.emplace_back(name, *val);
            }
        }
        s.finish();
    }
    top.finish();
    if (!err.empty()) return source + ": " + err;
    // Cross-checks between sections.
    if (c.camera.backend == "virtual-rig" && c.led.link != "virtual" && c.led.link != "none")
        return source + ": led.link: the virtual rig's frames are lit by its own MCU; use \"virtual\" (got \"" +
               c.led.link + "\")";
    if (c.led.link == "virtual" && c.camera.backend != "virtual-rig")
        return source + ": led.link: \"virtual\" needs camera.backend = \"virtual-rig\"";
    if (c.led.link == "replay" && c.camera.backend != "replay")
        return source + ": led.link: \"replay\" needs camera.backend = \"replay\"";
    out = std::move(c);
    return {};
}

std::string load_daemon_config(const std::string& path, DaemonConfig& out) {
    std::string text;
    if (auto e = read_file_at_most(path, kMaxTomlFileBytes, "a configuration file", text, "cannot read the configuration file");
        !e.empty())
        return e;
    const auto slash = path.rfind('/');
    const std::string base = slash == std::string::npos ? "." : path.substr(0, slash);
    if (auto e = parse_daemon_config(text, path, base, out); !e.empty()) return e;
    const std::string rig_path = resolve(base, out.rig_file);
    if (auto e = load_rig_file(rig_path, out.rig); !e.empty()) return path + ": rig.file: " + e;
    out.rig_file = rig_path;
    return select_noise_curve(out);
}

std::string load_picking_models(DaemonConfig& c) {
    c.picking_models.reset();
    if (!c.picking.enabled) return {};
    auto models = std::make_shared<std::vector<pose::PartModel>>();
    for (const std::string& name : c.picking.models) {
        pose::PartModel m;
        if (auto e = picking::resolve_model(name, c.base_dir, m); !e.empty()) return c.source + ": picking.models: " + printable(e);
        models->push_back(std::move(m));
    }
    c.picking_models = std::move(models);
    return {};
}

std::string check_startup(DaemonConfig& c) {
    const std::string& src = c.source;
    if (c.noise.empty())
        if (auto e = select_noise_curve(c); !e.empty()) return e;
    if (auto e = load_picking_models(c); !e.empty()) return e;
    // The extractor, as Daemon::start makes it.
    {
        ExtractorParams params = c.rig.params;
        params.two_shot.noise = NoiseModel::fit(c.noise);
        params.two_shot_paper.hs_plane = HsPlane::Hexagon;
        FastOptions fo;
        fo.threads = c.pipeline.threads;
        fo.confidence = c.pipeline.confidence;
        fo.isa = c.pipeline.isa;
        std::string err;
        if (!make_fast_extractor(Method::TwoShot, c.rig.rig, params, fo, err)) return src + ": pipeline: " + err;
    }
    // The camera backend, as Daemon::start opens it (no device: libcamera's is opened at start only).
    std::int64_t exposure_us = c.camera.exposure_us;
    if (c.camera.backend == "virtual-rig") {
        camera::VirtualRigConfig vc;
        vc.sim = sim::default_config(c.virtual_rig.scene, c.virtual_rig.seed, c.rig.rig.size());
        vc.sim.ring.rig = c.rig.rig;
        if (c.rig.radius_mm) vc.sim.ring.radius_mm = *c.rig.radius_mm;
        vc.sim.scene.width = c.camera.width;
        vc.sim.scene.height = c.camera.height;
        vc.sim.scene.size_given = true;
        vc.sim.sensor.noise = c.virtual_rig.noise;
        (void)sim::apply_isp_colour(c.virtual_rig.isp, vc.sim.sensor); // checked with the configuration
        vc.faults = c.virtual_rig.faults;
        vc.buffers = c.camera.buffers; // no truth_log: --check writes nothing
        std::string err;
        auto cam = camera::VirtualRigCamera::create(std::move(vc), err);
        if (!cam) return src + ": virtual_rig: " + err;
        if (const std::string& log = c.virtual_rig.truth_log; !log.empty()) {
            // Opened (truncated) at start; here only its folder is checked, so --check writes nothing.
            const auto slash = log.rfind('/');
            const std::string folder = slash == std::string::npos ? "." : slash == 0 ? "/" : log.substr(0, slash);
            if (::access(folder.c_str(), W_OK) != 0)
                return src + ": virtual_rig.truth_log: cannot write " + log + " (" + folder + ": " + std::strerror(errno) + ")";
        }
        if (exposure_us == 0) exposure_us = cam->auto_exposure_us();
        if (static_cast<double>(exposure_us) * c.camera.fps >= 0.9e6)
            return src + ": camera.fps: " + std::to_string(c.camera.fps) + " fps leaves no room for the " +
                   std::to_string(exposure_us) + " us exposure";
    } else if (c.camera.backend == "replay") {
        std::string err;
        if (!camera::ReplayCamera::open(c.camera.replay_dir, err)) return src + ": camera.replay_dir: " + err;
    }
    // The LED controller's SET_TIMING (LedController::start), within the MCU's ranges (docs/mcu-protocol.md).
    if (c.led.link == "virtual" || c.led.link == "serial") {
        const double period = std::round(1e6 / c.camera.fps);
        if (!(period >= RFC_FRAME_PERIOD_MIN_US && period <= RFC_FRAME_PERIOD_MAX_US))
            return src + ": camera.fps: a frame period of " + std::to_string(period) + " us is outside the MCU's " +
                   std::to_string(RFC_FRAME_PERIOD_MIN_US) + ".." + std::to_string(RFC_FRAME_PERIOD_MAX_US) + " us";
        const auto p = static_cast<std::int64_t>(period);
        if (exposure_us < 1 || exposure_us > p - static_cast<std::int64_t>(RFC_FRAME_GAP_MIN_US))
            return src + ": camera.exposure_us: " + std::to_string(exposure_us) + " us does not fit the " + std::to_string(p) +
                   " us frame period at camera.fps (at most the period - " + std::to_string(RFC_FRAME_GAP_MIN_US) + " us)";
        const std::int64_t d = c.led.flash_delay_us;
        if (d > exposure_us)
            return src + ": led.flash_delay_us: " + std::to_string(d) + " us is longer than the " + std::to_string(exposure_us) +
                   " us exposure";
        const std::int64_t w = c.led.flash_window_us ? static_cast<std::int64_t>(c.led.flash_window_us)
                                                     : (exposure_us > 2 * d ? exposure_us - 2 * d : 1);
        const std::string which = c.led.flash_window_us ? "led.flash_window_us: " : "led.flash_window_us: 0 (exposure - 2 x delay) gives ";
        if (w > exposure_us - d)
            return src + ": " + which + std::to_string(w) + " us, more than the exposure (" + std::to_string(exposure_us) +
                   " us) less led.flash_delay_us (" + std::to_string(d) + " us)";
        if (w > static_cast<std::int64_t>(RFC_FLASH_WINDOW_MAX_US) || w < static_cast<std::int64_t>(RFC_PWM_PERIOD_MIN_US))
            return src + ": " + which + std::to_string(w) + " us, outside the MCU's " + std::to_string(RFC_PWM_PERIOD_MIN_US) +
                   ".." + std::to_string(RFC_FLASH_WINDOW_MAX_US) + " us";
        // The calibration's duties, uploaded at start (Daemon::load_calibration).
        const std::string& cal = c.calibration.file;
        std::error_code ec;
        if (!cal.empty() && std::filesystem::exists(cal, ec)) {
            calib::CalibrationData data;
            calib::McuDutyTable table{};
            std::string e = calib::load_calibration_file(cal, data);
            if (e.empty() && data.leds.size() != static_cast<std::size_t>(c.rig.rig.size()))
                e = cal + ": " + std::to_string(data.leds.size()) + " LEDs, the rig has " + std::to_string(c.rig.rig.size());
            if (e.empty()) e = calib::mcu_duty_table(data, table);
            if (!e.empty()) return src + ": calibration.file: " + e;
        }
    }
    return {};
}

NoiseChoice noise_from_calibration(const DaemonConfig& c, const calib::CalibrationData& data) {
    using Origin = DaemonConfig::NoiseOrigin;
    NoiseChoice out;
    const std::string& cal = c.calibration.file;
    out.noise = calib::calibration_noise(data, cal, c.rig.noise, out.warning);
    // The ring's chroma as the camera sees it (TwoShotParams::ring_chroma): from the calibration's common
    // saturation, unless the rig file sets it.
    out.ring_chroma = c.rig.ring_chroma_given ? c.rig.params.two_shot.ring_chroma : ring_chroma_from_saturation(data.saturation);
    out.origin = !data.noise.empty() ? Origin::Calibration : !c.rig.noise.empty() ? Origin::Rig : Origin::Default;
    out.source = describe_noise_source(c, out.origin, out.noise, data.created_utc);
    return out;
}

std::string describe_noise_source(const DaemonConfig& c, DaemonConfig::NoiseOrigin origin, const NoiseCurve& noise,
                                  const std::string& measured) {
    switch (origin) {
    case DaemonConfig::NoiseOrigin::Calibration:
        return "calibration file " + c.calibration.file + " (" + describe_curve(noise) + ", measured " + measured + ")";
    case DaemonConfig::NoiseOrigin::Rig: return "rig file " + c.rig_file + " [noise] (" + describe_curve(noise) + ")";
    case DaemonConfig::NoiseOrigin::Default: break;
    }
    return "the default sensor's (IMX296 class behind sRGB, " + describe_curve(noise) +
           "): neither the calibration nor the rig file has a [noise]";
}

std::string select_noise_curve(DaemonConfig& c) {
    using Origin = DaemonConfig::NoiseOrigin;
    c.noise_warning.clear();
    const std::string& cal = c.calibration.file;
    std::error_code ec;
    if (!cal.empty() && std::filesystem::exists(cal, ec)) {
        calib::CalibrationData data;
        if (auto e = calib::load_calibration_file(cal, data); !e.empty()) return c.source + ": calibration.file: " + e;
        NoiseChoice n = noise_from_calibration(c, data);
        c.noise = std::move(n.noise);
        c.rig.params.two_shot.ring_chroma = n.ring_chroma;
        c.noise_origin = n.origin;
        c.noise_source = std::move(n.source);
        c.noise_warning = std::move(n.warning);
        return {};
    }
    if (!c.rig.noise.empty()) {
        c.noise = c.rig.noise;
        c.noise_origin = Origin::Rig;
    } else {
        c.noise = NoiseCurve::default_sensor();
        c.noise_origin = Origin::Default;
    }
    c.noise_source = describe_noise_source(c, c.noise_origin, c.noise, "");
    return {};
}

} // namespace rfcam::daemon
