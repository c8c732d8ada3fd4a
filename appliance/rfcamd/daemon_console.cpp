// SPDX-License-Identifier: MIT
// rfcamd's ConsoleBackend: status from the health counters, config over the file's TOML, LED tests and uploads via the MCU.
#include "daemon_console.hpp"

#include "atomic_file.hpp"
#include "image_io.hpp"
#include "log.hpp"
#include "virtual_calibration_rig.hpp"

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
        mcu = "mcu: link " + std::string(st == 1 ? "up" : st == 2 ? "reconnecting" : "down") + ", " + hooks_.leds->identity();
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
                       {"extraction.us_last", h.extraction_us_last},
                       {"extraction.us_max", h.extraction_us_max},
                       {"clients.connected", h.clients_connected},
                       {"clients.total", h.clients_total},
                       {"clients.frames_sent", h.frames_sent},
                       {"mcu.reports", h.mcu_reports},
                       {"mcu.resets", h.mcu_resets},
                       {"mcu.events_lost", h.mcu_events_lost}});
    if (hooks_.leds) {
        const mculink::LinkStats s = hooks_.leds->link_stats();
        v.insert(v.end(), {{"mcu.frames_ok", s.frames_ok}, {"mcu.crc_errors", s.crc_errors}, {"mcu.timeouts", s.timeouts}});
    }
    std::lock_guard lock(mutex_);
    v.insert(v.end(), {{"console.captures", captures_},
                       {"console.config_saves", saves_},
                       {"console.led_tests", led_tests_},
                       {"console.uploads", uploads_},
                       {"calibration.frames", calib_rig_ ? static_cast<std::uint64_t>(calib_rig_->frames()) : 0}});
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
    if (!hooks_.virtual_ring)
        return "calibration on this camera is not implemented: it needs frames at chosen duties and exposures, which "
               "rfcamd provides on the virtual rig only (camera.backend = \"virtual-rig\")";
    if (hooks_.config->calibration.file.empty()) return "calibration.file is not set in " + hooks_.config->source;
    if (!calib_rig_) {
        // The virtual rig's own ring (true responses, cross-talk) in front of a
        // white card: a separate render, so the stream keeps running unchanged.
        auto r = std::make_unique<calib::VirtualCalibrationRig>();
        if (auto e = r->setup(*hooks_.virtual_ring); !e.empty()) return "virtual rig: " + e;
        calib_rig_ = std::move(r);
    }
    rig_busy_ = true;
    rig = calib_rig_.get();
    RFCAM_LOG(Console, Info) << "calibration started on " << calib_rig_->describe();
    return {};
}

void DaemonConsoleBackend::release_calibration_rig() {
    std::lock_guard lock(mutex_);
    rig_busy_ = false;
}

std::string DaemonConsoleBackend::calibration_path() { return hooks_.config->calibration.file; }

std::string DaemonConsoleBackend::upload_calibration(const calib::CalibrationData& data, std::string& info) {
    calib::McuDutyTable table{};
    if (auto e = calib::mcu_duty_table(data, table); !e.empty()) return e;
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
    return {};
}

} // namespace rfcam::daemon
