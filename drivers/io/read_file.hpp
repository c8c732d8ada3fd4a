// SPDX-License-Identifier: MIT
// Reading a whole file that rfcam accepts only up to a documented size.
#pragma once

#include <cerrno>
#include <cstddef>
#include <cstring>
#include <fstream>
#include <string>
#include <vector>

namespace rfcam {

/// The most a TOML file rfcam reads may hold: rig files, the daemon's
/// configuration, calibration files, scene and capture descriptions, replay
/// manifests (the largest shipped is under 8 KB). A larger file, or a device
/// that never ends, is refused after reading this much + 1.
inline constexpr std::size_t kMaxTomlFileBytes = std::size_t{1} << 20;

/// Reads `path` into `out` (a std::string or a byte vector). At most
/// max_bytes + 1 bytes are read, whatever the file (a pipe or a device too),
/// so that more is refused without reading it all. Empty on success, else one
/// line starting with the path; `what` names the kind of file ("an image file").
/// `cannot_open`, if given, is the error after the path when the file cannot
/// be opened (a reader's established message); else "cannot open (reason)".
template <class Bytes>
std::string read_file_at_most(const std::string& path, std::size_t max_bytes, const char* what, Bytes& out,
                              const char* cannot_open = nullptr) {
    std::ifstream in(path, std::ios::binary);
    if (!in) return path + ": " + (cannot_open ? std::string(cannot_open) : "cannot open (" + std::string(std::strerror(errno)) + ")");
    out.clear();
    std::vector<char> chunk(std::size_t{1} << 16);
    while (in && out.size() <= max_bytes) {
        in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
        const auto n = static_cast<std::size_t>(in.gcount());
        out.insert(out.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n));
    }
    if (in.bad()) return path + ": read error";
    if (out.size() > max_bytes)
        return path + ": more than " + std::to_string(max_bytes) + " bytes, the most " + what + " may have";
    return {};
}

} // namespace rfcam
