// SPDX-License-Identifier: MIT
// Helpers for the daemon tests: a config for the virtual rig, raw sockets on loopback, frame decoding.
#pragma once

#include "daemon.hpp"
#include "protocol.hpp"
#include "stream_client.hpp"

#include <doctest/doctest.h>

#include <arpa/inet.h>
#include <cstdio>
#include <fcntl.h>
#include <fstream>
#include <sstream>
#include <netinet/in.h>
#include <string>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

namespace rfcam::dtest {

struct RunResult {
    int exit_code = -1;
    std::string output; // stdout and stderr
};

/// Runs `cmd` through the shell under `timeout seconds` (a command that
/// should stop on its own but hangs fails the test rather than wedging it).
inline RunResult run_command(const std::string& cmd, int seconds) {
    RunResult r;
    FILE* p = popen(("timeout " + std::to_string(seconds) + " " + cmd + " 2>&1").c_str(), "r");
    REQUIRE(p);
    char buf[4096];
    std::size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.output.append(buf, n);
    const int status = pclose(p);
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    return r;
}

/// The whole file as a string ("" when it cannot be read).
inline std::string slurp(const std::string& path) {
    std::ifstream in(path);
    std::stringstream ss;
    ss << in.rdbuf();
    return ss.str();
}

#ifdef RFCAMD_PATH
/// Starts the built rfcamd with `config` as a child process, its stdout and
/// stderr into `log`. Returns the child's pid (or -1).
inline pid_t spawn_rfcamd(const std::string& config, const std::string& log) {
    const pid_t pid = fork();
    if (pid == 0) {
        const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        dup2(fd, 2);
        dup2(fd, 1);
        // Through the shell so that RFCAMD_CMD may carry the cross build's
        // emulator; `exec` keeps the child's pid the daemon's.
        const std::string cmd = std::string("exec ") + RFCAMD_CMD + " --config '" + config + "'";
        execl("/bin/sh", "sh", "-c", cmd.c_str(), static_cast<char*>(nullptr));
        _exit(127);
    }
    return pid;
}
#endif

inline std::string sim_config(int width, int height, double fps, int port, const std::string& extra = "") {
    return "[camera]\nbackend = \"virtual-rig\"\nwidth = " + std::to_string(width) + "\nheight = " + std::to_string(height) +
           "\nfps = " + std::to_string(fps) + "\n[rig]\nfile = \"" RFCAM_SOURCE_DIR "/config/rig-8.toml\"\n[health]\nlog_interval_s = 0\n" +
           "[server]\nbind = \"127.0.0.1\"\nport = " + std::to_string(port) + "\n" + extra; // `extra` continues [server]
}

/// A raw loopback TCP connection (for malformed requests).
inline int raw_connect(int port) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) < 0) {
        ::close(fd);
        return -1;
    }
    timeval tv{3, 0};
    setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
    return fd;
}

/// Reads until the peer closes or 3 s pass; returns the bytes.
inline std::vector<std::uint8_t> read_until_close(int fd, std::size_t limit = 1 << 16) {
    std::vector<std::uint8_t> out;
    std::uint8_t buf[4096];
    for (int i = 0; i < 1000 && out.size() < limit; ++i) {
        const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
        if (n <= 0) break;
        out.insert(out.end(), buf, buf + n);
    }
    return out;
}

inline std::vector<std::uint8_t> header_bytes(std::uint32_t magic, std::uint16_t version, std::uint16_t type,
                                              std::uint32_t id, std::uint32_t len) {
    std::vector<std::uint8_t> v;
    proto::Header h;
    h.magic = magic;
    h.version = version;
    h.type = type;
    h.request_id = id;
    h.payload_bytes = len;
    proto::put_header(v, h);
    return v;
}

#ifdef RFCAM_SOURCE_DIR
/// rfcamd in-process on the virtual rig (320x240, 20 fps, the shipped 8-LED rig), started.
inline std::unique_ptr<daemon::Daemon> start_daemon(const std::string& extra = "") {
    daemon::DaemonConfig c;
    REQUIRE(parse_daemon_config(dtest::sim_config(320, 240, 20.0, 0, extra), "test.toml", ".", c) == "");
    REQUIRE(load_rig_file(RFCAM_SOURCE_DIR "/config/rig-8.toml", c.rig) == "");
    c.log_level = "warn";
    auto d = std::make_unique<daemon::Daemon>(std::move(c));
    REQUIRE_MESSAGE(d->start() == 0, d->error());
    return d;
}
#endif

} // namespace rfcam::dtest
