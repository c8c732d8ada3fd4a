// SPDX-License-Identifier: MIT
// One serial-console session: lines in, command replies out (each ending with a prompt), calibration on its own thread.
#include "console_session.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>

namespace rfcam::console {

namespace {

std::vector<std::string> split_words(const std::string& line) {
    std::vector<std::string> w;
    std::size_t i = 0;
    while (i < line.size()) {
        while (i < line.size() && line[i] == ' ') ++i;
        std::size_t j = i;
        while (j < line.size() && line[j] != ' ') ++j;
        if (j > i) w.push_back(line.substr(i, j - i));
        i = j;
    }
    return w;
}

bool to_int(const std::string& s, int& out) {
    auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size();
}

bool to_double(const std::string& s, double& out) {
    auto r = std::from_chars(s.data(), s.data() + s.size(), out);
    return r.ec == std::errc() && r.ptr == s.data() + s.size() && std::isfinite(out);
}

std::string fmt(double v, int digits) {
    char b[64];
    std::snprintf(b, sizeof b, "%.*f", digits, v);
    return b;
}

struct CommandHelp {
    const char* name;
    const char* usage;
    const char* text;
};

constexpr CommandHelp kCommands[] = {
    {"help", "help [COMMAND]", "list the commands, or explain one"},
    {"status", "status", "state of the appliance and of a running calibration"},
    {"health", "health", "counters: frames, link errors, console errors"},
    {"get", "get [KEY]", "show one configuration value, or all of them"},
    {"set", "set KEY VALUE", "change a configuration value (validated; 'save' persists it)"},
    {"save", "save", "write the configuration file atomically"},
    {"led", "led off | led LED | led LED CHANNEL DUTY",
     "light LED (0..N-1) white at duty 0.5, or one sub-LED (r|g|b) at DUTY (0..1); 'led off' ends the test"},
    {"pattern", "pattern H|HBAR|off", "light pattern H (M1) or H-bar (M2) continuously, or stop"},
    {"capture", "capture PATH", "capture one frame to a PNG file"},
    {"calibrate", "calibrate [dry-run] [KEY=VALUE ...]",
     "calibrate the LED colors on a white target: roi=X,Y,W,H levels=N min-duty=D max-duty=D exposure-ms=E "
     "mode=per-led|shared max-residual=R max-hue-error=DEG naive=on|off tone=auto|srgb|linear|gamma|gamma:G "
     "noise=on|off; runs in the background"},
    {"cancel", "cancel", "stop a running calibration (nothing is written)"},
    {"quit", "quit", "end the session"},
};

} // namespace

ConsoleSession::ConsoleSession(ConsoleBackend& backend, Output output)
    : ConsoleSession(backend, std::move(output), Options{}) {}

ConsoleSession::ConsoleSession(ConsoleBackend& backend, Output output, Options options)
    : backend_(backend), output_(std::move(output)), options_(std::move(options)), reader_(options_.max_line) {}

ConsoleSession::~ConsoleSession() {
    cancel_ = true;
    if (job_.joinable()) job_.join();
}

void ConsoleSession::wait_idle() {
    if (job_.joinable()) job_.join();
}

ConsoleSession::Counters ConsoleSession::counters() const {
    std::lock_guard lock(state_mutex_);
    return counters_;
}

void ConsoleSession::write(std::string_view text) {
    std::lock_guard lock(out_mutex_);
    if (output_) output_(text);
}

void ConsoleSession::reply(const std::vector<std::string>& lines, bool error) {
    std::string out;
    for (const std::string& l : lines) out += (error ? "error: " : "") + l + "\r\n";
    out += options_.prompt;
    if (error) {
        std::lock_guard lock(state_mutex_);
        ++counters_.errors;
    }
    write(out);
}

void ConsoleSession::greet() {
    write("rfcam serial console; 'help' lists the commands\r\n" + options_.prompt);
}

void ConsoleSession::feed(std::string_view bytes) {
    reader_.feed(
        bytes, [this](const LineReader::Line& l) { on_line(l); },
        options_.echo ? LineReader::Echo([this](std::string_view e) { write(e); }) : LineReader::Echo());
}

void ConsoleSession::on_line(const LineReader::Line& line) {
    {
        std::lock_guard lock(state_mutex_);
        ++counters_.lines;
        counters_.non_printable_bytes += static_cast<std::uint64_t>(line.non_printable);
        if (line.overlong) ++counters_.overlong;
    }
    // Abandoned: "^C" and a fresh prompt on a new line, as a terminal shows it.
    if (line.interrupted) return write("^C\r\n" + options_.prompt);
    if (line.overlong)
        return reply({"line too long (more than " + std::to_string(options_.max_line) + " bytes), discarded"}, true);
    const std::vector<std::string> words = split_words(line.text);
    if (line.non_printable > 0) {
        if (words.empty()) { // pure noise: counted, not answered, so noise cannot flood the link
            std::lock_guard lock(state_mutex_);
            ++counters_.noise_lines;
            return;
        }
        return reply({"line has " + std::to_string(line.non_printable) + " non-printable byte(s), ignored"}, true);
    }
    if (words.empty()) return reply({});
    {
        std::lock_guard lock(state_mutex_);
        ++counters_.commands;
    }
    run_command(words);
}

std::vector<std::string> ConsoleSession::help(const std::string& topic) const {
    std::vector<std::string> out;
    for (const CommandHelp& c : kCommands) {
        if (!topic.empty() && topic != c.name) continue;
        std::string u = c.usage;
        if (u.size() < 40) u.append(40 - u.size(), ' ');
        out.push_back(topic.empty() ? "  " + u + " " + c.text : std::string(c.usage) + ": " + c.text);
    }
    return out;
}

void ConsoleSession::run_command(const std::vector<std::string>& w) {
    const std::string& cmd = w[0];
    const std::size_t args = w.size() - 1;
    auto usage = [&](const char* name) {
        for (const CommandHelp& c : kCommands)
            if (cmd == c.name) return reply({std::string(name) + ": usage: " + c.usage}, true);
        reply({"bad arguments"}, true);
    };
    if (cmd == "help") {
        if (args > 1) return usage("help");
        std::vector<std::string> h = help(args ? w[1] : std::string());
        if (h.empty()) return reply({"help: no command '" + w[1] + "' ('help' lists them)"}, true);
        if (!args) h.insert(h.begin(), "commands:");
        return reply(h);
    }
    if (cmd == "status") {
        if (args) return usage("status");
        std::vector<std::string> s = backend_.status();
        {
            std::lock_guard lock(state_mutex_);
            s.push_back(running_ ? "calibration: running; last step: " + job_step_
                                 : "calibration: idle" + (last_result_.empty() ? std::string() : "; last: " + last_result_));
        }
        return reply(s);
    }
    if (cmd == "health") {
        if (args) return usage("health");
        std::vector<std::string> out;
        for (const auto& [k, v] : backend_.health()) out.push_back(k + " " + std::to_string(v));
        const Counters c = counters();
        out.push_back("console.lines " + std::to_string(c.lines));
        out.push_back("console.errors " + std::to_string(c.errors));
        out.push_back("console.overlong_lines " + std::to_string(c.overlong));
        out.push_back("console.non_printable_bytes " + std::to_string(c.non_printable_bytes));
        out.push_back("console.noise_lines " + std::to_string(c.noise_lines));
        out.push_back("console.calibrations " + std::to_string(c.calibrations));
        out.push_back("console.calibrations_failed " + std::to_string(c.calibrations_failed));
        return reply(out);
    }
    if (cmd == "get") {
        if (args > 1) return usage("get");
        std::vector<std::string> keys = args ? std::vector<std::string>{w[1]} : backend_.config_keys();
        std::vector<std::string> out;
        for (const std::string& k : keys) {
            std::string v;
            if (auto e = backend_.config_get(k, v); !e.empty()) return reply({"get: " + e}, true);
            out.push_back(k + " = " + v);
        }
        return reply(out);
    }
    if (cmd == "set") {
        if (args != 2) return usage("set");
        if (auto e = backend_.config_set(w[1], w[2]); !e.empty()) return reply({"set: " + e}, true);
        std::string v;
        backend_.config_get(w[1], v);
        return reply({"ok: " + w[1] + " = " + v + " (not saved; 'save' persists it)"});
    }
    if (cmd == "save") {
        if (args) return usage("save");
        std::string where;
        if (auto e = backend_.config_save(where); !e.empty()) return reply({"save: " + e}, true);
        return reply({"ok: saved " + where});
    }
    if (cmd == "led") {
        LedTest t;
        const int n = backend_.led_count();
        if (args == 1 && w[1] == "off") {
            t.kind = LedTest::Kind::Off;
        } else if (args == 1 || args == 3) {
            if (!to_int(w[1], t.led) || t.led < 0 || t.led >= n)
                return reply({"led: LED must be 0.." + std::to_string(n - 1) + " or 'off', got '" + w[1] + "'"}, true);
            if (args == 1) {
                t.kind = LedTest::Kind::Led;
                t.duty = 0.5;
            } else {
                t.kind = LedTest::Kind::Channel;
                const std::string& c = w[2];
                if (c == "r" || c == "R" || c == "0") t.channel = 0;
                else if (c == "g" || c == "G" || c == "1") t.channel = 1;
                else if (c == "b" || c == "B" || c == "2") t.channel = 2;
                else return reply({"led: CHANNEL must be r, g or b, got '" + c + "'"}, true);
                if (!to_double(w[3], t.duty) || t.duty < 0.0 || t.duty > 1.0)
                    return reply({"led: DUTY must be a number in 0..1, got '" + w[3] + "'"}, true);
            }
        } else {
            return usage("led");
        }
        if (running_) return reply({"led: calibration is running ('cancel' first)"}, true);
        if (auto e = backend_.led_test(t); !e.empty()) return reply({"led: " + e}, true);
        if (t.kind == LedTest::Kind::Off) return reply({"ok: LED test off"});
        if (t.kind == LedTest::Kind::Led) return reply({"ok: LED " + w[1] + " white at duty 0.50"});
        return reply({"ok: LED " + w[1] + " " + std::string(1, "RGB"[t.channel]) + " at duty " + fmt(t.duty, 3)});
    }
    if (cmd == "pattern") {
        if (args != 1) return usage("pattern");
        LedTest t;
        std::string p = w[1];
        for (char& ch : p) ch = static_cast<char>(ch >= 'a' && ch <= 'z' ? ch - 32 : ch);
        if (p == "H") t.kind = LedTest::Kind::Pattern, t.slot = 0;
        else if (p == "HBAR" || p == "H-BAR") t.kind = LedTest::Kind::Pattern, t.slot = 1;
        else if (p == "OFF") t.kind = LedTest::Kind::Off;
        else return reply({"pattern: expected H, HBAR or off, got '" + w[1] + "'"}, true);
        if (running_) return reply({"pattern: calibration is running ('cancel' first)"}, true);
        if (auto e = backend_.led_test(t); !e.empty()) return reply({"pattern: " + e}, true);
        return reply({t.kind == LedTest::Kind::Off ? "ok: pattern off" : std::string("ok: pattern ") + (t.slot ? "HBAR" : "H") + " on"});
    }
    if (cmd == "capture") {
        if (args != 1) return usage("capture");
        if (running_) return reply({"capture: calibration is running ('cancel' first)"}, true);
        std::string info;
        if (auto e = backend_.capture_to_file(w[1], info); !e.empty()) return reply({"capture: " + e}, true);
        return reply({"ok: wrote " + w[1] + " (" + info + ")"});
    }
    if (cmd == "calibrate") return start_calibration(w);
    if (cmd == "cancel") {
        if (args) return usage("cancel");
        if (!running_) return reply({"cancel: no calibration is running"}, true);
        cancel_ = true;
        return reply({"ok: cancelling the calibration"});
    }
    if (cmd == "quit" || cmd == "exit") {
        if (args) return usage("quit");
        quit_ = true;
        write("bye\r\n");
        return;
    }
    std::string name = cmd.size() > 32 ? cmd.substr(0, 32) + "..." : cmd;
    reply({"unknown command '" + name + "' ('help' lists the commands)"}, true);
}

void ConsoleSession::start_calibration(const std::vector<std::string>& w) {
    if (running_) return reply({"calibrate: a calibration is already running ('status' shows it, 'cancel' stops it)"}, true);
    bool dry_run = false;
    std::vector<std::string> opts;
    for (std::size_t i = 1; i < w.size(); ++i) {
        if (w[i] == "dry-run") dry_run = true;
        else opts.push_back(w[i]);
    }
    calib::CalibrationOptions options;
    if (auto e = calib::parse_calibration_options(opts, options); !e.empty()) return reply({e}, true);
    calib::CalibrationRig* rig = nullptr;
    if (auto e = backend_.acquire_calibration_rig(rig); !e.empty() || !rig)
        return reply({"calibrate: " + (e.empty() ? std::string("no calibration rig") : e)}, true);
    if (job_.joinable()) job_.join(); // the previous run has ended (running_ is false)
    cancel_ = false;
    running_ = true;
    {
        std::lock_guard lock(state_mutex_);
        job_step_ = "starting";
    }
    reply({"ok: calibration started" + std::string(dry_run ? " (dry run: nothing written)" : "") +
           "; progress follows as [calibrate] lines, 'cancel' stops it"});
    job_ = std::thread([this, rig, options, dry_run] { calibration_thread(rig, options, dry_run); });
}

void ConsoleSession::async_line(const std::string& line) { write("[calibrate] " + line + "\r\n"); }

void ConsoleSession::calibration_thread(calib::CalibrationRig* rig, calib::CalibrationOptions options, bool dry_run) {
    calib::CalibrationResult res;
    const std::string err = calib::run_calibration(
        *rig, options,
        [this](const std::string& l) {
            {
                std::lock_guard lock(state_mutex_);
                job_step_ = l;
            }
            async_line(l);
        },
        res, &cancel_);
    backend_.release_calibration_rig();
    std::string summary;
    bool ok = err.empty();
    if (ok) {
        async_line("result: common value " + fmt(res.data.value, 3) + ", saturation " + fmt(res.data.saturation, 3) +
                   ", worst hue error " + fmt(res.worst_hue_error_deg, 2) + " deg (before " +
                   fmt(res.worst_naive_hue_error_deg, 1) + " deg)");
        for (std::size_t i = 0; i < res.leds.size(); ++i) {
            const calib::LedReport& l = res.leds[i];
            async_line("LED " + std::to_string(i) + ": target " + fmt(l.target_hue_deg, 1) + " deg, hue error " +
                       fmt(l.hue_error_deg, 2) + " deg (model " + fmt(l.model_hue_error_deg, 2) + ", before " +
                       fmt(std::max(l.naive_hue_error_deg, l.naive_hbar_hue_error_deg), 1) + "), saturation " +
                       fmt(l.saturation, 3) + " (target " + fmt(res.data.saturation, 3) + "), fit residual " +
                       fmt(100.0 * res.data.leds[i].model.residual, 2) + "%");
        }
        if (!dry_run) {
            const std::string path = backend_.calibration_path();
            if (auto e = calib::save_calibration_file(path, res.data); !e.empty()) {
                ok = false;
                summary = "failed: writing the calibration: " + e;
            } else {
                async_line("wrote " + path + " (previous kept as " + path + ".prev)");
                std::string info;
                if (auto u = backend_.upload_calibration(res.data, info); !u.empty()) {
                    ok = false;
                    summary = "failed: upload to the MCU: " + u;
                } else {
                    async_line("uploaded: " + info);
                }
            }
        }
        if (ok)
            summary = "done: worst hue error " + fmt(res.worst_hue_error_deg, 2) + " deg" + (dry_run ? " (dry run)" : "");
    } else {
        summary = (err == "cancelled" ? "cancelled: nothing written" : "refused: " + err);
    }
    {
        std::lock_guard lock(state_mutex_);
        ++counters_.calibrations;
        if (!ok) ++counters_.calibrations_failed;
        last_result_ = summary;
    }
    running_ = false;
    write("[calibrate] " + summary + "\r\n" + options_.prompt);
}

} // namespace rfcam::console
