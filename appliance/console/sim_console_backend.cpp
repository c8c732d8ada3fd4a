// SPDX-License-Identifier: MIT
// An in-process ConsoleBackend: the virtual rig on a white card and a simulated MCU behind the host link.
#include "sim_console_backend.hpp"

#include "atomic_file.hpp"
#include "image_io.hpp"

#include <sim_transport.hpp>

#include <atomic>
#include <charconv>
#include <chrono>
#include <cmath>
#include <thread>

namespace rfcam::console {

namespace {

/// The keys and what each accepts (a stand-in for rfcamd's configuration).
struct KeySpec {
    const char* key;
    const char* initial;
    double lo, hi; // numeric range; lo > hi: one of the words in `words`
    const char* words;
};

constexpr KeySpec kKeys[] = {
    {"camera.exposure_ms", "10", 0.01, 1000.0, ""},
    {"camera.fps", "30", 1.0, 120.0, ""},
    {"pipeline.method", "two-shot", 1.0, 0.0, "two-shot single-shot"},
    {"stream.port", "7070", 1.0, 65535.0, ""},
    {"mcu.trigger", "master", 1.0, 0.0, "master follower"},
};

const KeySpec* find_key(const std::string& k) {
    for (const KeySpec& s : kKeys)
        if (k == s.key) return &s;
    return nullptr;
}

} // namespace

/// Adds a frame period to every calibration capture, as a real camera takes.
class SimConsoleBackend::DelayedRig final : public calib::CalibrationRig {
public:
    DelayedRig(calib::CalibrationRig& inner, int delay_ms) : inner_(inner), delay_ms_(delay_ms) {}
    Rig rig() const override { return inner_.rig(); }
    double nominal_exposure_ms() const override { return inner_.nominal_exposure_ms(); }
    std::string describe() const override { return inner_.describe(); }
    calib::CameraTone tone_curve() const override { return inner_.tone_curve(); }
    double analog_gain() const override { return inner_.analog_gain(); }
    std::uint64_t frames() const { return frames_.load(); }
    std::string capture(const std::vector<double>& duty, double exposure_ms, ColorImage& out) override {
        ++frames_;
        if (delay_ms_ > 0) std::this_thread::sleep_for(std::chrono::milliseconds(delay_ms_));
        return inner_.capture(duty, exposure_ms, out);
    }

private:
    calib::CalibrationRig& inner_;
    int delay_ms_;
    std::atomic<std::uint64_t> frames_{0};
};

SimConsoleBackend::SimConsoleBackend(Options options) : options_(std::move(options)) {
    link_ = std::make_unique<mculink::McuLink>(std::make_unique<mculink::SimTransport>(mcu_));
    for (const KeySpec& s : kKeys) config_[s.key] = s.initial;
}

SimConsoleBackend::~SimConsoleBackend() = default;

std::string SimConsoleBackend::init() {
    std::lock_guard lock(mutex_);
    if (auto e = rig_.setup(options_.ring, options_.target); !e.empty()) return "virtual rig: " + e;
    delayed_ = std::make_unique<DelayedRig>(rig_, options_.frame_delay_ms);
    if (int r = link_->identify(); r != 0) return "simulated MCU: identify failed (" + std::to_string(r) + ")";
    return {};
}

std::vector<std::string> SimConsoleBackend::status() {
    std::lock_guard lock(mutex_);
    mculink::Status st;
    const bool mcu_ok = link_->get_status(&st) == 0;
    return {"state: " + std::string(rig_busy_ ? "calibrating" : "streaming") + " (virtual rig, " +
                std::to_string(rig_.rig().size()) + " LEDs, " + std::to_string(options_.target.width) + "x" +
                std::to_string(options_.target.height) + ")",
            "mcu: " + std::string(mcu_ok ? "ok" : "no reply") + ", patterns valid 0x" +
                std::to_string(mcu_ok ? st.patterns_valid : 0) + ", fault " + std::to_string(mcu_ok ? st.fault : 0),
            "led test: " + led_state_, "calibration: " + calibration_in_use_};
}

std::vector<std::pair<std::string, std::uint64_t>> SimConsoleBackend::health() {
    std::lock_guard lock(mutex_);
    const mculink::LinkStats& s = link_->stats();
    return {{"mcu.frames_ok", s.frames_ok},     {"mcu.crc_errors", s.crc_errors}, {"mcu.timeouts", s.timeouts},
            {"mcu.uploads", uploads_},          {"camera.captures", captures_},   {"config.saves", saves_},
            {"rig.calibration_frames", delayed_ ? delayed_->frames() : 0}};
}

std::vector<std::string> SimConsoleBackend::config_keys() {
    std::vector<std::string> k;
    for (const KeySpec& s : kKeys) k.push_back(s.key);
    return k;
}

std::string SimConsoleBackend::config_get(const std::string& key, std::string& value) {
    std::lock_guard lock(mutex_);
    auto it = config_.find(key);
    if (it == config_.end()) return "unknown key '" + key + "' ('get' lists the keys)";
    value = it->second;
    return {};
}

std::string SimConsoleBackend::config_set(const std::string& key, const std::string& value) {
    const KeySpec* s = find_key(key);
    if (!s) return "unknown key '" + key + "' ('get' lists the keys)";
    if (s->lo <= s->hi) {
        double v = 0.0;
        auto r = std::from_chars(value.data(), value.data() + value.size(), v);
        if (r.ec != std::errc() || r.ptr != value.data() + value.size() || !std::isfinite(v) || v < s->lo || v > s->hi)
            return key + " must be a number in " + std::to_string(s->lo) + ".." + std::to_string(s->hi) + ", got '" + value + "'";
    } else {
        const std::string words = s->words;
        bool ok = false;
        std::size_t i = 0;
        while (i <= words.size()) {
            const std::size_t j = std::min(words.find(' ', i), words.size());
            if (words.substr(i, j - i) == value) ok = true;
            i = j + 1;
        }
        if (!ok) return key + " must be one of: " + words + ", got '" + value + "'";
    }
    std::lock_guard lock(mutex_);
    config_[key] = value;
    return {};
}

std::string SimConsoleBackend::config_save(std::string& where) {
    std::lock_guard lock(mutex_);
    std::string text = "# rfcam configuration (written by the console's 'save')\n";
    std::string table;
    for (const auto& [k, v] : config_) {
        const auto dot = k.find('.');
        const std::string t = k.substr(0, dot), name = k.substr(dot + 1);
        if (t != table) text += "\n[" + t + "]\n", table = t;
        const KeySpec* s = find_key(k);
        text += name + " = " + (s && s->lo <= s->hi ? v : "\"" + v + "\"") + "\n";
    }
    if (auto e = calib::write_file_atomic(options_.config_path, text, true); !e.empty()) return e;
    ++saves_;
    where = options_.config_path;
    return {};
}

int SimConsoleBackend::led_count() {
    std::lock_guard lock(mutex_);
    return rig_.rig().size();
}

std::string SimConsoleBackend::led_test(const LedTest& t) {
    std::lock_guard lock(mutex_);
    if (rig_busy_) return "the LEDs are calibrating";
    switch (t.kind) {
    case LedTest::Kind::Off: led_state_ = "off"; break;
    case LedTest::Kind::Led: led_state_ = "LED " + std::to_string(t.led) + " white"; break;
    case LedTest::Kind::Channel:
        led_state_ = "LED " + std::to_string(t.led) + " " + std::string(1, "RGB"[t.channel]) + " " + std::to_string(t.duty);
        break;
    case LedTest::Kind::Pattern: led_state_ = t.slot ? "pattern HBAR" : "pattern H"; break;
    }
    return {};
}

std::string SimConsoleBackend::capture_to_file(const std::string& path, std::string& info) {
    std::lock_guard lock(mutex_);
    if (rig_busy_) return "the camera is calibrating";
    std::vector<double> duty(static_cast<std::size_t>(3 * rig_.rig().size()), 0.5);
    ColorImage img;
    if (auto e = rig_.capture(duty, 0.0, img); !e.empty()) return e;
    if (auto e = save_color_png(path, img); !e.empty()) return e;
    ++captures_;
    info = std::to_string(img.width) + "x" + std::to_string(img.height) + ", white";
    return {};
}

std::string SimConsoleBackend::acquire_calibration_rig(calib::CalibrationRig*& rig) {
    std::lock_guard lock(mutex_);
    if (rig_busy_) return "the rig is in use";
    if (!delayed_) return "backend not initialized";
    rig_busy_ = true;
    rig = delayed_.get();
    return {};
}

void SimConsoleBackend::release_calibration_rig() {
    std::lock_guard lock(mutex_);
    rig_busy_ = false;
}

std::string SimConsoleBackend::calibration_path() { return options_.calibration_path; }

std::string SimConsoleBackend::upload_calibration(const calib::CalibrationData& data, std::string& info) {
    std::lock_guard lock(mutex_);
    calib::McuDutyTable table{};
    if (auto e = calib::mcu_duty_table(data, table); !e.empty()) return e;
    for (unsigned slot = 0; slot < 2; ++slot)
        if (int r = link_->set_pattern(slot, table[slot]); r != 0)
            return "SET_PATTERN slot " + std::to_string(slot) + " failed (" + std::to_string(r) + ")";
    ++uploads_;
    calibration_in_use_ = data.created_utc + " (" + data.method + ")";
    info = "patterns H and H-bar (2 x 24 12-bit duties) to the MCU";
    return {};
}

} // namespace rfcam::console
