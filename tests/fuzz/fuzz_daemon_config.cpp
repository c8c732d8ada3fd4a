// SPDX-License-Identifier: MIT
// rfcamd's configuration reader (parse_daemon_config; no writer exists, so
// no round trip): any text either gets one printable line of error starting
// with the file's name, or a configuration whose every value is in its
// documented range (docs/daemon.md), numbers finite (nan and inf refused),
// cross-checks holding; the same text parses to the same configuration again.
#include "config.hpp"
#include "fuzz_check.hpp"

#include <arpa/inet.h>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <sstream>
#include <string>
#include <string_view>

using rfcam::daemon::DaemonConfig;

namespace {

/// Every value of the configuration, exactly (doubles in hex).
std::string dump(const DaemonConfig& c) {
    std::ostringstream o;
    o << std::hexfloat;
    const auto& cam = c.camera;
    o << cam.backend << '|' << cam.id << '|' << cam.width << '|' << cam.height << '|' << cam.fps << '|' << cam.exposure_us
      << '|' << cam.analogue_gain << '|' << cam.pixel_format << '|' << cam.buffers << '|' << cam.replay_dir << '\n';
    o << c.rig_file << '\n';
    const auto& v = c.virtual_rig;
    o << v.scene << '|' << v.seed << '|' << v.noise << '|' << v.truth_log << '|' << v.faults.drop_every << '|'
      << v.faults.wrong_pattern_every << '|' << v.faults.jitter_every << '|' << v.faults.jitter_us << '|';
    for (auto r : v.faults.mcu_reset_at) o << r << ',';
    o << '\n';
    const auto& l = c.led;
    o << l.link << '|' << l.device << '|' << l.baud << '|' << l.flash_delay_us << '|' << l.flash_window_us << '|'
      << l.host_timeout_ms << '|' << l.select << '\n';
    o << c.gpio.backend << '|' << c.gpio.chip << '|' << c.gpio.pattern_select_line << '|' << c.gpio.strobe_line << '\n';
    o << c.pairing.tolerance_us << '|' << c.pairing.timestamp_offset_us << '|' << c.pairing.report_wait_ms << '|'
      << c.pairing.max_gap_frames << '\n';
    o << c.pipeline.threads << '|' << c.pipeline.confidence << '|' << c.pipeline.isa << '\n';
    const auto& s = c.server;
    o << s.bind << '|' << s.port << '|' << s.max_clients << '|' << s.max_request_bytes << '|' << s.idle_timeout_ms << '|'
      << s.send_timeout_ms << '|' << s.token << '\n';
    o << c.health.log_interval_s << '|' << c.health.stall_frames << '\n';
    o << c.console.device << '|' << c.console.baud << '|' << c.console.echo << '\n';
    o << c.calibration.file << '\n' << c.log_level << '\n';
    for (const auto& [k, lv] : c.log_categories) o << k << '=' << lv << ',';
    return o.str();
}

bool one_of(const std::string& v, std::initializer_list<const char*> allowed) {
    for (const char* a : allowed)
        if (v == a) return true;
    return false;
}

} // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    DaemonConfig c;
    const std::string err = rfcam::daemon::parse_daemon_config(text, "fuzz.toml", "", c);
    if (!err.empty()) {
        FUZZ_CHECK_ERROR_LINE(err, "fuzz.toml");
        return 0;
    }
    const auto& cam = c.camera;
    FUZZ_CHECK(one_of(cam.backend, {"libcamera", "virtual-rig", "replay"}));
    FUZZ_CHECK(cam.width >= 16 && cam.width <= 4096 && cam.height >= 16 && cam.height <= 4096);
    FUZZ_CHECK(std::isfinite(cam.fps) && cam.fps >= 0.1 && cam.fps <= 120.0);
    FUZZ_CHECK(std::isfinite(cam.analogue_gain) && cam.analogue_gain >= 1.0 && cam.analogue_gain <= 64.0);
    FUZZ_CHECK(cam.exposure_us >= 0 && static_cast<double>(cam.exposure_us) * cam.fps < 1e6);
    FUZZ_CHECK(cam.backend != "replay" || !cam.replay_dir.empty());
    FUZZ_CHECK(cam.backend != "libcamera" || cam.exposure_us > 0);
    FUZZ_CHECK(cam.buffers >= 2 && cam.buffers <= 32);
    FUZZ_CHECK(std::isfinite(c.pairing.max_gap_frames) && c.pairing.max_gap_frames >= 1.0 && c.pairing.max_gap_frames <= 16.0);
    FUZZ_CHECK(one_of(c.led.link, {"serial", "virtual", "replay", "none"}));
    FUZZ_CHECK(c.led.link != "virtual" || cam.backend == "virtual-rig");
    FUZZ_CHECK(c.led.link != "replay" || cam.backend == "replay");
    FUZZ_CHECK(cam.backend != "virtual-rig" || c.led.link == "virtual" || c.led.link == "none");
    FUZZ_CHECK(c.led.select != "gpio" || (c.gpio.backend != "none" && c.gpio.pattern_select_line >= 0));
    FUZZ_CHECK(c.server.port >= 0 && c.server.port <= 65535 && c.server.max_clients >= 1);
    in_addr a{};
    FUZZ_CHECK(inet_pton(AF_INET, c.server.bind.c_str(), &a) == 1);
    FUZZ_CHECK(c.console.device.empty() || c.console.device[0] == '/');
    // No hidden state: the same text gives the same configuration.
    DaemonConfig again;
    FUZZ_CHECK(rfcam::daemon::parse_daemon_config(text, "fuzz.toml", "", again).empty());
    FUZZ_CHECK(dump(c) == dump(again));
    return 0;
}
