// SPDX-License-Identifier: MIT
// Atomic file replacement: temp file + fsync + rename, optionally keeping the old file as PATH.prev.
#include "atomic_file.hpp"

#include "read_file.hpp"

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
    return read_file_at_most(path, kMaxTomlFileBytes, "a TOML file", out);
}

std::string write_file_atomic(const std::string& path, std::string_view content, bool keep_previous) {
    if (path.empty()) return "empty file name";
    const std::string suffix = ".tmp." + std::to_string(::getpid());
    if (keep_previous && ::access(path.c_str(), F_OK) == 0) {
        // PATH.prev becomes a second name of the file now at PATH (never
        // written in place: PATH is replaced by a rename below), so keeping
        // it reads nothing, whatever its size. Where the file system has no
        // hard links, a copy, of a file no larger than a TOML file may be.
        const std::string prev = path + ".prev", prev_tmp = prev + suffix;
        ::unlink(prev_tmp.c_str());
        if (::link(path.c_str(), prev_tmp.c_str()) != 0) {
            if (errno != EPERM && errno != EXDEV && errno != EMLINK && errno != ENOTSUP && errno != EOPNOTSUPP &&
                errno != ENOSYS)
                return errno_text(path, "cannot keep the previous file");
            std::string old;
            if (auto e = read_file(path, old); !e.empty()) return e;
            if (auto e = write_synced(prev_tmp, old); !e.empty()) return e;
        }
        if (auto e = replace(prev_tmp, prev); !e.empty()) return e;
    }
    const std::string tmp = path + suffix;
    if (auto e = write_synced(tmp, content); !e.empty()) return e;
    if (auto e = replace(tmp, path); !e.empty()) return e;
    sync_dir(path);
    return {};
}

} // namespace rfcam::calib
