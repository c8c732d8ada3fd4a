// SPDX-License-Identifier: MIT
// Shared helpers for the console tests: a temp directory and the in-process backend.
#pragma once

#include "sim_console_backend.hpp"

#include <doctest/doctest.h>

#include <filesystem>
#include <string>
#include <unistd.h>

namespace rfcam::console::test {

inline std::string temp_dir(const std::string& tag) {
    auto d = std::filesystem::temp_directory_path() / ("rfcam-console-" + tag + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(d);
    std::filesystem::create_directories(d);
    return d.string();
}

/// The virtual rig with +-25% LED spread and cross-talk, files in `dir`.
inline SimConsoleBackend::Options backend_options(const std::string& dir, int frame_delay_ms = 0) {
    SimConsoleBackend::Options o;
    o.ring = sim::RingModel::regular(8);
    o.ring.randomize_response(0.25, 5);
    o.config_path = dir + "/rfcamd.toml";
    o.calibration_path = dir + "/calibration.toml";
    o.frame_delay_ms = frame_delay_ms;
    return o;
}

} // namespace rfcam::console::test
