// SPDX-License-Identifier: MIT
// rfcamd: the appliance daemon. Configuration, lifecycle, signals, systemd readiness and watchdog.
#include "config.hpp"
#include "daemon.hpp"
#include "log.hpp"

#include <csignal>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#if defined(__GLIBC__)
#include <malloc.h>
#endif

#ifdef RFCAM_HAVE_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace {

void notify(const char* state) {
#ifdef RFCAM_HAVE_SYSTEMD
    sd_notify(0, state);
#else
    (void)state;
#endif
}

std::uint64_t watchdog_usec() {
#ifdef RFCAM_HAVE_SYSTEMD
    std::uint64_t usec = 0;
    if (sd_watchdog_enabled(0, &usec) > 0) return usec;
#endif
    return 0;
}

int usage(const char* argv0, int code) {
    std::fprintf(code ? stderr : stdout,
                 "usage: %s --config FILE [--check]\n"
                 "  --config FILE  TOML configuration (config/rfcamd.toml, config/sim.toml)\n"
                 "  --check        validate the configuration and exit\n"
                 "  --version      print the version and build features\n",
                 argv0);
    return code;
}

} // namespace

int main(int argc, char** argv) {
#if defined(__GLIBC__)
    // Frame-sized buffers (0.3-7 MB each) get their own mappings, returned to
    // the kernel when freed. glibc's default raises this threshold after the
    // first such free, after which they come from the per-thread arenas and
    // stay resident as fragmentation: 5 MiB at 1024x768 (docs/performance.md).
    mallopt(M_MMAP_THRESHOLD, 128 * 1024);
#endif
    using namespace rfcam::daemon;
    std::string config_path;
    bool check_only = false;
    for (int i = 1; i < argc; ++i) {
        const std::string a = argv[i];
        if (a == "--config" && i + 1 < argc) config_path = argv[++i];
        else if (a.rfind("--config=", 0) == 0) config_path = a.substr(9);
        else if (a == "--check") check_only = true;
        else if (a == "--help" || a == "-h") return usage(argv[0], 0);
        else if (a == "--version") {
            std::printf("rfcamd %s features:%s%s%s virtual-rig replay\n", RFCAM_VERSION,
#ifdef RFCAM_HAVE_LIBCAMERA
                        " libcamera",
#else
                        "",
#endif
#ifdef RFCAM_HAVE_GPIOD
                        " gpiod",
#else
                        "",
#endif
#ifdef RFCAM_HAVE_SYSTEMD
                        " systemd"
#else
                        ""
#endif
            );
            return 0;
        } else {
            std::fprintf(stderr, "rfcamd: unknown argument '%s'\n", a.c_str());
            return usage(argv[0], 2);
        }
    }
    if (config_path.empty()) return usage(argv[0], 2);

    // --check and the start run the same validation: the file, then everything the
    // start derives from it (docs/daemon.md, "Configuration keys"). A bad
    // configuration is one line naming the file and the key, and exit status 2.
    DaemonConfig config;
    std::string err = load_daemon_config(config_path, config);
    if (err.empty()) err = check_startup(config);
    if (!err.empty()) {
        RFCAM_LOG(Config, Error) << err;
        return 2;
    }
    if (check_only) {
        std::printf("%s: ok\n", config_path.c_str());
        return 0;
    }

    // Signals are taken by this thread only (sigtimedwait below): block them
    // before any other thread starts so every thread inherits the mask.
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    sigaddset(&set, SIGHUP);
    pthread_sigmask(SIG_BLOCK, &set, nullptr);
    std::signal(SIGPIPE, SIG_IGN);

    const int health_interval_s = config.health.log_interval_s;
    Daemon daemon(std::move(config));
    if (int r = daemon.start(); r < 0) {
        RFCAM_LOG(Daemon, Error) << "cannot start: " << daemon.error();
        notify("STATUS=failed to start");
        daemon.stop();
        return 1;
    }
    notify("READY=1\nSTATUS=serving edge frames");
    const std::uint64_t wd_usec = watchdog_usec();
    // Ping at a third of the watchdog interval, and only while healthy (the capture loop is
    // alive and frames are published, docs/daemon.md "Recovery"): a wedged pipeline then gets
    // restarted by systemd.
    const long tick_ms = wd_usec ? static_cast<long>(std::max<std::uint64_t>(wd_usec / 3000, 50)) : 1000;
    int exit_code = 0;
    std::time_t last_health = std::time(nullptr);
    for (;;) {
        timespec ts{tick_ms / 1000, (tick_ms % 1000) * 1'000'000};
        const int sig = sigtimedwait(&set, nullptr, &ts);
        if (sig == SIGTERM || sig == SIGINT) {
            RFCAM_LOG(Daemon, Info) << "signal " << strsignal(sig) << ": stopping";
            break;
        }
        if (sig == SIGHUP) daemon.log_health();
        if (!daemon.healthy()) {
            RFCAM_LOG(Daemon, Error) << "unhealthy (capture loop stopped, or nothing published for health.stall_frames "
                                        "frame periods): exiting for a restart";
            exit_code = 1;
            break;
        }
        if (wd_usec) notify("WATCHDOG=1");
        if (health_interval_s > 0 && std::time(nullptr) - last_health >= health_interval_s) {
            last_health = std::time(nullptr);
            daemon.log_health();
        }
    }
    notify("STOPPING=1");
    daemon.stop();
    return exit_code;
}
