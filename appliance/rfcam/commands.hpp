// SPDX-License-Identifier: MIT
// Subcommands of the `rfcam` tool. Each lives in its own cmd_*.cpp file and
// registers itself on the CLI11 app; its callback stores the process exit
// code (0 ok, 1 runtime failure, 2 bad input or usage).
#pragma once

#include <CLI/CLI.hpp>

namespace rfcam::cli {

/// Exit codes shared by every subcommand.
enum Exit : int { kOk = 0, kFailure = 1, kBadInput = 2 };

void register_extract(CLI::App& app, int& exit_code);
// Weak so the tool links while a subcommand's file is absent.
[[gnu::weak]] void register_sim(CLI::App& app, int& exit_code);
[[gnu::weak]] void register_eval(CLI::App& app, int& exit_code);
[[gnu::weak]] void register_client(CLI::App& app, int& exit_code); // get, stream, status
[[gnu::weak]] void register_pick(CLI::App& app, int& exit_code);   // bin picking (cmd_pick.cpp)

} // namespace rfcam::cli
