// SPDX-License-Identifier: MIT
// rfcam: the command-line tool (offline extraction, virtual rig, evaluation).
#include "commands.hpp"

#include <cstdio>

int main(int argc, char** argv) {
    CLI::App app{"rfcam: depth edges with a rainbow flash camera"};
    app.require_subcommand(1);
    app.set_version_flag("--version", "rfcam 0.1.0");
    int exit_code = rfcam::cli::kOk;
    rfcam::cli::register_extract(app, exit_code);
    if (rfcam::cli::register_sim) rfcam::cli::register_sim(app, exit_code);
    if (rfcam::cli::register_eval) rfcam::cli::register_eval(app, exit_code);
    if (rfcam::cli::register_client) rfcam::cli::register_client(app, exit_code);
    if (rfcam::cli::register_pick) rfcam::cli::register_pick(app, exit_code);
    try {
        app.parse(argc, argv);
    } catch (const CLI::CallForHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForAllHelp& e) {
        return app.exit(e);
    } catch (const CLI::CallForVersion& e) {
        return app.exit(e);
    } catch (const CLI::ParseError& e) {
        std::fprintf(stderr, "rfcam: %s\n", e.what());
        return rfcam::cli::kBadInput;
    }
    return exit_code;
}
