// SPDX-License-Identifier: MIT
// The console's command interpreter (ConsoleSession over a recording
// backend): any byte stream, however it arrives, gives replies of printable
// text and line ends only; every line but pure noise is answered with
// exactly one prompt; the backend only ever sees LED tests within the ring
// and the duty range.
#include "console_session.hpp"
#include "fuzz_check.hpp"

#include <cstdint>
#include <map>
#include <string>
#include <string_view>

namespace {

using namespace rfcam;
using namespace rfcam::console;

class FuzzBackend final : public ConsoleBackend {
public:
    std::vector<std::string> status() override { return {"state: streaming", "fps: 15.0"}; }
    std::vector<std::pair<std::string, std::uint64_t>> health() override { return {{"dropped", 0}, {"resets", 1}}; }
    std::vector<std::string> config_keys() override {
        std::vector<std::string> k;
        for (const auto& [key, v] : config_) k.push_back(key);
        return k;
    }
    std::string config_get(const std::string& key, std::string& value) override {
        const auto it = config_.find(key);
        if (it == config_.end()) return "unknown key";
        value = it->second;
        return {};
    }
    std::string config_set(const std::string& key, const std::string& value) override {
        const auto it = config_.find(key);
        if (it == config_.end()) return "unknown key";
        it->second = value;
        return {};
    }
    std::string config_save(std::string& where) override {
        where = "/nonexistent/rfcamd.toml";
        return {};
    }
    int led_count() override { return 8; }
    std::string led_test(const LedTest& t) override {
        FUZZ_CHECK(t.led >= 0 && t.led < 8);
        FUZZ_CHECK(t.channel >= 0 && t.channel < 3);
        FUZZ_CHECK(t.duty >= 0.0 && t.duty <= 1.0);
        FUZZ_CHECK(t.slot == 0 || t.slot == 1);
        return {};
    }
    std::string capture_to_file(const std::string&, std::string&) override { return "no camera here"; }
    std::string acquire_calibration_rig(calib::CalibrationRig*&) override { return "no rig here"; }
    void release_calibration_rig() override {}
    std::string calibration_path() override { return "/nonexistent/calibration.toml"; }
    std::string upload_calibration(const calib::CalibrationData&, std::string&) override { return "no MCU here"; }

private:
    std::map<std::string, std::string> config_{{"camera.fps", "15"}, {"pipeline.threads", "2"}, {"log.level", "info"}};
};

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    FuzzBackend backend;
    std::string out;
    ConsoleSession session(backend, [&](std::string_view s) { out.append(s); });
    session.greet();
    const std::string prompt = "rfcam> ";
    // Fed in chunks of 1..32 bytes (the first byte says); a second line
    // reader with the session's limit tells which lines end in each chunk
    // and which of them must be answered: all but pure line noise
    // (non-printable bytes and blanks only, docs/console.md). Each answer
    // ends with one prompt.
    if (size == 0) return 0;
    const std::size_t chunk = 1 + data[0] % 32;
    std::string_view in(reinterpret_cast<const char*>(data + 1), size - 1);
    LineReader shadow(256);
    while (!in.empty() && !session.quit_requested()) {
        const std::string_view part = in.substr(0, chunk);
        in.remove_prefix(part.size());
        std::size_t expected = 0;
        shadow.feed(part, [&](const LineReader::Line& l) {
            const bool words = l.text.find_first_not_of(' ') != std::string::npos;
            expected += !(l.non_printable > 0 && !words && !l.interrupted && !l.overlong);
        });
        out.clear();
        session.feed(part);
        session.wait_idle();
        for (char c : out) FUZZ_CHECK((c >= 0x20 && c < 0x7f) || c == '\r' || c == '\n');
        // Prompts at the start of a line or right after another (a blank
        // line's answer is a bare prompt: the terminal echoed the line end).
        // A reply may quote the user's text, which may hold "rfcam> " too.
        std::size_t prompts = 0;
        std::size_t last_end = std::string::npos;
        for (std::size_t at = out.find(prompt); at != std::string::npos; at = out.find(prompt, at + 1))
            if (at == 0 || out[at - 1] == '\n' || at == last_end) ++prompts, last_end = at + prompt.size();
        if (session.quit_requested()) {
            FUZZ_CHECK(prompts <= expected);
            break;
        }
        FUZZ_CHECK(prompts == expected);
        if (expected > 0) FUZZ_CHECK(out.compare(out.size() - prompt.size(), prompt.size(), prompt) == 0);
    }
    return 0;
}
