// SPDX-License-Identifier: MIT
// Atomic file replacement: temp file + fsync + rename, optionally keeping the old file as PATH.prev.
#include "atomic_file.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <filesystem>
#include <unistd.h>

namespace rfcam::calib {

namespace {

std::string errno_text(const std::string& path, const char* what) {
    return path + ": " + what + ": " + std::strerror(errno);
}

// Writes and fsyncs a fresh file (O_EXCL: a stale temp from a crash is removed first).
std::string write_synced(const std::string& path, std::string_view content) {
    ::unlink(path.c_str());
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0644);
    if (fd < 0) return errno_text(path, "cannot create");
    std::size_t done = 0;
    while (done < content.size()) {
        const ssize_t n = ::write(fd, content.data() + done, content.size() - done);
        if (n < 0) {
            if (errno == EINTR) continue;
            std::string e = errno_text(path, "write failed");
            ::close(fd);
            ::unlink(path.c_str());
            return e;
        }
        done += static_cast<std::size_t>(n);
    }
    if (::fsync(fd) != 0) {
        std::string e = errno_text(path, "fsync failed");
        ::close(fd);
        ::unlink(path.c_str());
        return e;
    }
    if (::close(fd) != 0) return errno_text(path, "close failed");
    return {};
}

std::string replace(const std::string& tmp, const std::string& path) {
    if (::rename(tmp.c_str(), path.c_str()) != 0) {
        std::string e = errno_text(path, "rename failed");
        ::unlink(tmp.c_str());
        return e;
    }
    return {};
}

void sync_dir(const std::string& path) {
    std::filesystem::path dir = std::filesystem::path(path).parent_path();
    if (dir.empty()) dir = ".";
    const int fd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (fd >= 0) {
        ::fsync(fd); // best effort: the rename is already atomic
        ::close(fd);
    }
}

} // namespace

std::string read_file(const std::string& path, std::string& out) {
    out.clear();
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) return errno_text(path, "cannot open");
    char buf[8192];
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0) {
            if (errno == EINTR) continue;
            std::string e = errno_text(path, "read failed");
            ::close(fd);
            return e;
        }
        if (n == 0) break;
        out.append(buf, static_cast<std::size_t>(n));
    }
    ::close(fd);
    return {};
}

std::string write_file_atomic(const std::string& path, std::string_view content, bool keep_previous) {
    if (path.empty()) return "empty file name";
    const std::string suffix = ".tmp." + std::to_string(::getpid());
    if (keep_previous && ::access(path.c_str(), F_OK) == 0) {
        std::string old;
        if (auto e = read_file(path, old); !e.empty()) return e;
        const std::string prev = path + ".prev";
        if (auto e = write_synced(prev + suffix, old); !e.empty()) return e;
        if (auto e = replace(prev + suffix, prev); !e.empty()) return e;
    }
    const std::string tmp = path + suffix;
    if (auto e = write_synced(tmp, content); !e.empty()) return e;
    if (auto e = replace(tmp, path); !e.empty()) return e;
    sync_dir(path);
    return {};
}

} // namespace rfcam::calib
