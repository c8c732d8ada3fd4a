// SPDX-License-Identifier: MIT
// The replay camera's manifest reader (parse_replay_manifest, what
// ReplayCamera::open reads before loading the frames): any text either gets
// one printable line of error starting with the manifest's path, or a
// manifest with a finite fps in 0.001..1000 (nan, inf, negative and zero
// refused) whose frame period, as the replay loop computes it, is a valid
// int64 of nanoseconds, at least one frame, slots 0 or 1, and file names
// without control characters.
#include "fuzz_check.hpp"
#include "rfcam/camera/replay_camera.hpp"

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
    const std::string_view text(reinterpret_cast<const char*>(data), size);
    rfcam::camera::ReplayManifest m;
    const std::string err = rfcam::camera::parse_replay_manifest(text, "replay/manifest.toml", m);
    if (!err.empty()) {
        FUZZ_CHECK_ERROR_LINE(err, "replay/manifest.toml");
        return 0;
    }
    FUZZ_CHECK(std::isfinite(m.fps) && m.fps >= rfcam::camera::kReplayMinFps && m.fps <= rfcam::camera::kReplayMaxFps);
    // ReplayCamera::loop(): static_cast<std::int64_t>(1e9 / fps), then added to steady_clock::now().
    const double period = 1e9 / m.fps;
    FUZZ_CHECK(period >= 1e6 && period <= 1e12);
    const auto ns = static_cast<std::int64_t>(period);
    FUZZ_CHECK(ns >= 1'000'000);
    FUZZ_CHECK(!m.frames.empty());
    for (const auto& f : m.frames) {
        FUZZ_CHECK(f.slot == 0 || f.slot == 1);
        FUZZ_CHECK(!f.file.empty());
        for (unsigned char c : f.file) FUZZ_CHECK(c >= 0x20 && c != 0x7f);
    }
    return 0;
}
