// SPDX-License-Identifier: MIT
// rfcamd's ConsoleBackend: status from the health counters, config over the file's TOML, LED tests and uploads via the MCU.
#include "daemon_console.hpp"

#include "atomic_file.hpp"
#include "image_io.hpp"
#include "log.hpp"
#include "rfcam/camera/clock.hpp"

#include <cmath>
#include <sstream>

namespace rfcam::daemon {

namespace {

void flatten(const toml::table& t, const std::string& prefix, std::vector<std::string>& out) {
    for (auto&& [k, v] : t) {
        const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
        if (const toml::table* sub = v.as_table()) flatten(*sub, key, out);
        else out.push_back(key);
    }
}

std::vector<std::string> split_key(const std::string& key) {
    std::vector<std::string> parts;
    std::size_t i = 0;
    while (i <= key.size()) {
        const std::size_t j = std::min(key.find('.', i), key.size());
        parts.push_back(key.substr(i, j - i));
        i = j + 1;
    }
    return parts;
}

std::string node_text(const toml::node& n) {
    if (auto s = n.value_exact<std::string>()) return *s; // strings shown bare, as `set` takes them
    std::ostringstream o;
    n.visit([&o](const auto& v) { o << v; });
    return o.str();
}

/// A typed value from console text: a TOML value when it parses as one
/// (15, 2.5, true, [1, 2], "quoted"), else the text as a string (a bare word).
toml::table parse_value(const std::string& text) {
    try {
        toml::table t = toml::parse("v = " + text);
        if (t.size() == 1) return t;
    } catch (const toml::parse_error&) {
    }
    toml::table t;
    t.insert("v", text);
    return t;
}

std::string fixed(double v, int digits) {
    std::ostringstream o;
    o.setf(std::ios::fixed);
    o.precision(digits);
    o << v;
    return o.str();
}

} // namespace

StreamCalibrationRig::StreamCalibrationRig(const ConsoleHooks& hooks, std::string description)
    : hooks_(hooks), description_(std::move(description)) {}

std::string StreamCalibrationRig::capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) {
    const int n = hooks_.config->rig.rig.size();
    if (duty.size() != static_cast<std::size_t>(3 * n))
        return "expected " + std::to_string(3 * n) + " duties, got " + std::to_string(duty.size());
    if (!(exposure_ms > 0.0) || !std::isfinite(exposure_ms)) return "exposure must be > 0 ms";
    LedController& leds = *hooks_.leds;
    // The exposure is the MCU's trigger pulse (the sensor in external-trigger
    // mode, the virtual rig likewise): SET_TIMING sets camera and flash together.
    const auto us = static_cast<std::uint32_t>(std::lround(exposure_ms * 1000.0));
    if (us != leds.exposure_us()) {
        std::string why;
        if (int r = leds.set_exposure(us, why); r < 0)
            return "exposure " + fixed(exposure_ms, 3) + " ms not applied (" + std::to_string(r) + "): " + why +
                   "; lower exposure-ms, or lower camera.fps";
    }
    // Both slots: whichever the MCU lights next is these duties.
    mculink::Duties d{};
    for (std::size_t c = 0; c < duty.size() && c < d.size(); ++c) d[c] = calib::to_mcu_duty(duty[c]);
    if (int r = leds.light_test(d); r < 0) return "the MCU refused the duties (" + std::to_string(r) + ")";
    const std::uint64_t uploaded_ns = camera::boottime_ns(); // both SET_PATTERNs acknowledged
    const double period_ms = 1000.0 / hooks_.config->camera.fps;
    const int timeout_ms = static_cast<int>(2000.0 + 4.0 * period_ms + 2.0 * exposure_ms) + hooks_.config->pairing.report_wait_ms;
    std::uint64_t sequence = 0;
    if (auto e = hooks_.grab_lit_after(uploaded_ns, timeout_ms, out, sequence); !e.empty()) return e;
    if (frames_ == 0) first_sequence_ = sequence;
    last_sequence_ = sequence;
    ++frames_;
    return {};
}

std::string StreamCalibrationRig::summary() const {
    const std::uint64_t n = frames_.load();
    return std::to_string(n) + " frames" +
           (n ? ", sensor sequences " + std::to_string(first_sequence_) + ".." + std::to_string(last_sequence_) : "");
}

std::string StreamCalibrationRig::restore_exposure() {
    const auto nominal = static_cast<std::uint32_t>(std::lround(hooks_.nominal_exposure_ms * 1000.0));
    std::string why;
    if (int r = hooks_.leds->set_exposure(nominal, why); r < 0)
        return "exposure " + std::to_string(nominal) + " us not restored (" + std::to_string(r) + "): " + why;
    return {};
}

DaemonConsoleBackend::DaemonConsoleBackend(ConsoleHooks hooks, std::string config_text)
    : hooks_(std::move(hooks)), calibration_in_use_(hooks_.calibration_in_use) {
    try {
        pending_ = toml::parse(config_text, hooks_.config->source);
    } catch (const toml::parse_error&) {
        pending_ok_ = false; // the daemon parsed it at start: only if the file changed since
    }
}

DaemonConsoleBackend::~DaemonConsoleBackend() = default;

std::vector<std::string> DaemonConsoleBackend::status() {
    const Health& h = *hooks_.health;
    const DaemonConfig& c = *hooks_.config;
    std::lock_guard lock(mutex_);
    const char* state = rig_busy_ ? "calibrating" : led_test_on_ ? "led test (stream held)" : "streaming";
    std::vector<std::string> lines;
    lines.push_back("state: " + std::string(state) + ", " + std::to_string(c.camera.width) + "x" +
                    std::to_string(c.camera.height) + " at " + fixed(c.camera.fps, 1) + " fps, " +
                    std::to_string(c.rig.rig.size()) + " LEDs");
    lines.push_back("camera: " + (hooks_.camera_describe ? hooks_.camera_describe() : std::string("?")));
    lines.push_back("frames: captured " + std::to_string(h.frames_captured.load()) + ", published " +
                    std::to_string(h.frames_published.load()) + ", dropped " + std::to_string(h.dropped_total()) +
                    ", clients " + std::to_string(h.clients_connected.load()));
    std::string mcu = "mcu: none";
    if (hooks_.leds) {
        const int st = h.mcu_state.load();
        mcu = "mcu: link " + std::string(st == 1 ? "up" : st == 2 ? "reconnecting" : "down") + ", fault " +
              mcu_fault_name(h.mcu_fault) + ", recoveries " + std::to_string(h.mcu_recoveries_total()) + ", " +
              hooks_.leds->identity();
    }
    lines.push_back(mcu);
    lines.push_back("led test: " + led_state_);
    lines.push_back("calibration: " + calibration_in_use_);
    return lines;
}

std::vector<std::pair<std::string, std::uint64_t>> DaemonConsoleBackend::health() {
    const Health& h = *hooks_.health;
    std::vector<std::pair<std::string, std::uint64_t>> v = {
        {"frames.captured", h.frames_captured},   {"frames.tagged", h.frames_tagged},
        {"frames.published", h.frames_published}, {"frames.dropped", h.dropped_total()},
    };
    for (int i = 0; i < static_cast<int>(DropReason::Count); ++i)
        v.emplace_back("dropped." + std::string(drop_reason_name(static_cast<DropReason>(i))),
                       h.dropped[static_cast<std::size_t>(i)].load());
    v.insert(v.end(), {{"pairs", h.pairs},
                       {"pairs.stale", h.pairs_stale},
                       {"pairs.pattern_repeats", h.pattern_repeats},
                       {"pairs.skipped_busy", h.pairs_skipped_busy},
                       {"pairs.averaged", h.pairs_averaged},
                       {"pairs.average_restarts", h.average_restarts},
                       {"extraction.us_last", h.extraction_us_last},
                       {"extraction.us_max", h.extraction_us_max},
                       {"clients.connected", h.clients_connected},
                       {"clients.total", h.clients_total},
                       {"clients.frames_sent", h.frames_sent},
                       {"mcu.reports", h.mcu_reports},
                       {"mcu.resets", h.mcu_resets},
                       {"mcu.events_lost", h.mcu_events_lost},
                       {"mcu.recoveries", h.mcu_recoveries_total()},
                       {"mcu.recovery_failures", h.mcu_recovery_failures}});
    if (hooks_.leds) {
        const mculink::LinkStats s = hooks_.leds->link_stats();
        v.insert(v.end(), {{"mcu.frames_ok", s.frames_ok}, {"mcu.crc_errors", s.crc_errors}, {"mcu.timeouts", s.timeouts}});
    }
    std::lock_guard lock(mutex_);
    v.insert(v.end(), {{"console.captures", captures_},
                       {"console.config_saves", saves_},
                       {"console.led_tests", led_tests_},
                       {"console.uploads", uploads_},
                       {"calibration.frames", calibration_frames_ + (calib_rig_ ? calib_rig_->frames() : 0)}});
    return v;
}

std::vector<std::string> DaemonConsoleBackend::config_keys() {
    std::lock_guard lock(mutex_);
    std::vector<std::string> keys;
    flatten(pending_, "", keys);
    return keys;
}

std::string DaemonConsoleBackend::config_get(const std::string& key, std::string& value) {
    std::lock_guard lock(mutex_);
    const toml::node* n = pending_.at_path(key).node();
    if (!n || n->is_table()) return "key '" + key + "' is not in " + hooks_.config->source + " ('get' lists the keys)";
    value = node_text(*n);
    return {};
}

std::string DaemonConsoleBackend::config_set(const std::string& key, const std::string& value) {
    std::lock_guard lock(mutex_);
    if (!pending_ok_) return hooks_.config->source + " did not parse: edit it by hand";
    const std::vector<std::string> parts = split_key(key);
    for (const std::string& p : parts)
        if (p.empty()) return "bad key '" + key + "' (section.key, e.g. health.log_interval_s)";
    // Edit a copy, and keep it only if the whole configuration still validates.
    toml::table next = pending_;
    toml::table* t = &next;
    for (std::size_t i = 0; i + 1 < parts.size(); ++i) {
        toml::node* n = t->get(parts[i]);
        if (!n) n = t->insert(parts[i], toml::table{}).first->second.as_table();
        if (!n->is_table()) return "'" + parts[i] + "' is not a section";
        t = n->as_table();
    }
    if (const toml::node* old = t->get(parts.back()); old && old->is_table())
        return "'" + key + "' is a section, not a key";
    toml::table v = parse_value(value);
    t->insert_or_assign(parts.back(), std::move(*v.get("v")));
    std::ostringstream text;
    text << next;
    DaemonConfig check;
    if (auto e = parse_daemon_config(text.str(), hooks_.config->source, hooks_.config->base_dir, check); !e.empty()) {
        const std::string prefix = hooks_.config->source + ": ";
        return e.rfind(prefix, 0) == 0 ? e.substr(prefix.size()) : e;
    }
    pending_ = std::move(next);
    RFCAM_LOG(Console, Info) << "set " << key << " = " << value << " (saved by 'save', used after a restart)";
    return {};
}

std::string DaemonConsoleBackend::config_save(std::string& where) {
    std::lock_guard lock(mutex_);
    if (!pending_ok_) return hooks_.config->source + " did not parse: edit it by hand";
    std::ostringstream text;
    text << "# rfcamd configuration, written by the serial console's 'save' (the previous file: .prev)\n" << pending_
         << "\n";
    if (auto e = calib::write_file_atomic(hooks_.config->source, text.str(), true); !e.empty()) return e;
    ++saves_;
    where = hooks_.config->source;
    RFCAM_LOG(Console, Info) << "configuration saved to " << where << " (previous kept as " << where << ".prev)";
    return {};
}

int DaemonConsoleBackend::led_count() { return hooks_.config->rig.rig.size(); }

std::string DaemonConsoleBackend::led_test(const console::LedTest& t) {
    std::lock_guard lock(mutex_);
    if (!hooks_.leds) return "no LED controller (led.link = \"" + hooks_.config->led.link + "\")";
    if (rig_busy_) return "the LEDs are calibrating";
    if (t.kind == console::LedTest::Kind::Off) {
        if (!led_test_on_) {
            led_state_ = "off";
            return {};
        }
        // (After a calibration whose restore failed: its exposure too.)
        const auto nominal = static_cast<std::uint32_t>(std::lround(hooks_.nominal_exposure_ms * 1000.0));
        std::string why;
        if (nominal > 0 && hooks_.leds->exposure_us() != nominal)
            if (int r = hooks_.leds->set_exposure(nominal, why); r < 0)
                return "restoring the exposure failed (" + std::to_string(r) + "): " + why + ": stream still held";
        if (int r = hooks_.leds->restore_patterns(); r < 0)
            return "restoring the patterns failed (" + std::to_string(r) + "): stream still held";
        hooks_.resume_stream();
        led_test_on_ = false;
        led_state_ = "off";
        RFCAM_LOG(Console, Info) << "LED test off: patterns restored, streaming";
        return {};
    }
    // The MCU has no continuous-PWM command: a test is a pattern both slots
    // flash on every trigger. The stream is held while it is lit, since its
    // frames are not lit by the pattern their report names.
    mculink::Duties d{};
    std::string what;
    const int n = led_count();
    switch (t.kind) {
    case console::LedTest::Kind::Led:
        if (t.led < 0 || t.led >= n) return "LED must be 0.." + std::to_string(n - 1);
        for (int c = 0; c < 3; ++c) d[static_cast<std::size_t>(3 * t.led + c)] = calib::to_mcu_duty(t.duty);
        what = "LED " + std::to_string(t.led) + " white at " + fixed(t.duty, 2);
        break;
    case console::LedTest::Kind::Channel:
        if (t.led < 0 || t.led >= n || t.channel < 0 || t.channel > 2) return "LED must be 0.." + std::to_string(n - 1);
        d[static_cast<std::size_t>(3 * t.led + t.channel)] = calib::to_mcu_duty(t.duty);
        what = "LED " + std::to_string(t.led) + " " + std::string(1, "RGB"[t.channel]) + " at " + fixed(t.duty, 2);
        break;
    case console::LedTest::Kind::Pattern:
    default: {
        if (t.slot < 0 || t.slot > 1) return "pattern must be H or HBAR";
        // The pattern in use (calibrated or ideal), lit in both slots.
        d = hooks_.leds->patterns()[static_cast<std::size_t>(t.slot)];
        what = t.slot ? "pattern HBAR" : "pattern H";
        break;
    }
    }
    if (!led_test_on_) hooks_.hold_stream();
    if (int r = hooks_.leds->light_test(d); r < 0) {
        // Put the normal patterns back so the stream can resume.
        if (hooks_.leds->restore_patterns() == 0) hooks_.resume_stream(), led_test_on_ = false;
        return "the MCU refused the test pattern (" + std::to_string(r) + ")";
    }
    led_test_on_ = true;
    led_state_ = what + " (stream held)";
    ++led_tests_;
    RFCAM_LOG(Console, Info) << "LED test: " << what << " (stream held until 'led off')";
    return {};
}

std::string DaemonConsoleBackend::capture_to_file(const std::string& path, std::string& info) {
    ColorImage m1;
    std::uint64_t id = 0, seq = 0;
    if (!hooks_.newest_m1 || !hooks_.newest_m1(m1, id, seq)) return "no frame published yet";
    if (auto e = save_color_png(path, m1); !e.empty()) return e;
    std::lock_guard lock(mutex_);
    ++captures_;
    info = std::to_string(m1.width) + "x" + std::to_string(m1.height) + ", pattern H (M1 of frame " + std::to_string(id) +
           ", sensor sequence " + std::to_string(seq) + ")";
    return {};
}

std::string DaemonConsoleBackend::acquire_calibration_rig(calib::CalibrationRig*& rig) {
    std::lock_guard lock(mutex_);
    if (rig_busy_) return "the rig is in use";
    if (led_test_on_) return "an LED test is on ('led off' first)";
    if (!hooks_.leds) return "no LED controller (led.link = \"" + hooks_.config->led.link + "\")";
    if (!hooks_.grab_lit_after || !(hooks_.nominal_exposure_ms > 0.0))
        return "this camera has no exposure to calibrate at (camera.exposure_us)";
    if (hooks_.config->calibration.file.empty()) return "calibration.file is not set in " + hooks_.config->source;
    // The daemon's own camera and MCU: the stream is held (nothing published)
    // while each frame is lit by the duties the routine asks for, exactly as
    // during an LED test. The technician puts a white target in view.
    const std::string camera = hooks_.camera_describe ? hooks_.camera_describe() : std::string("camera");
    calib_rig_ = std::make_unique<StreamCalibrationRig>(hooks_, "rfcamd: " + camera + ", MCU " + hooks_.leds->identity());
    hooks_.hold_stream();
    rig_busy_ = true;
    led_state_ = "calibrating (stream held)";
    rig = calib_rig_.get();
    RFCAM_LOG(Console, Info) << "calibration started on " << calib_rig_->describe() << " (stream held)";
    return {};
}

void DaemonConsoleBackend::release_calibration_rig() {
    std::lock_guard lock(mutex_);
    // The patterns in use and the stream's exposure back, then publishing, as
    // at the end of an LED test. (A successful calibration's patterns follow
    // in upload_calibration(), with the stream held across that upload.)
    std::string err = calib_rig_ ? calib_rig_->restore_exposure() : std::string();
    if (int r = hooks_.leds->restore_patterns(); r < 0 && err.empty())
        err = "restoring the patterns failed (" + std::to_string(r) + ")";
    const std::string frames = calib_rig_ ? calib_rig_->summary() : std::string("0 frames");
    if (calib_rig_) calibration_frames_ += calib_rig_->frames();
    calib_rig_.reset();
    rig_busy_ = false;
    if (err.empty()) {
        hooks_.resume_stream();
        led_state_ = "off";
        RFCAM_LOG(Console, Info) << "calibration finished (" << frames
                                 << "): patterns in use and exposure restored, streaming";
    } else {
        // Keep the hold: frames lit by unknown duties must not be paired. `led off` retries.
        led_test_on_ = true;
        led_state_ = "calibration not undone (" + err + "; stream held, 'led off' retries)";
        RFCAM_LOG(Console, Error) << "after calibration (" << frames << "): " << err << "; stream held until 'led off'";
    }
}

std::string DaemonConsoleBackend::calibration_path() { return hooks_.config->calibration.file; }

std::string DaemonConsoleBackend::upload_calibration(const calib::CalibrationData& data, std::string& info) {
    calib::McuDutyTable table{};
    if (auto e = calib::mcu_duty_table(data, table); !e.empty()) return e;
    {
        std::lock_guard lock(mutex_);
        if (!hooks_.leds) return "no LED controller";
        // Frames exposed while the slots change may hold the old H with the new
        // H-bar: hold the stream across the upload.
        hooks_.hold_stream();
        const int r = hooks_.leds->upload_patterns(table[0], table[1]);
        hooks_.resume_stream();
        if (r < 0) return "SET_PATTERN failed (" + std::to_string(r) + ")";
        ++uploads_;
        calibration_in_use_ = data.created_utc + " (" + data.method + ", " + hooks_.config->calibration.file + ")";
        info = "patterns H and H-bar (2 x 24 12-bit duties) to the MCU, slots 0 and 1";
        RFCAM_LOG(Console, Info) << "calibration uploaded: " << calibration_in_use_;
    }
    // Building the extractors for the new noise curve takes tens of ms at
    // 1024x768: outside the console's lock, so what reads its state meanwhile
    // (STATUS, INFO) does not wait for it.
    if (hooks_.apply_calibration) info += "; " + hooks_.apply_calibration(data);
    return {};
}

} // namespace rfcam::daemon
