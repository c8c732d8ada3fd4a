// SPDX-License-Identifier: MIT
// Atomic file replacement: temp file + fsync + rename, optionally keeping the old file as PATH.prev.
#pragma once

#include <string>
#include <string_view>

namespace rfcam::calib {

/// Writes `content` to `path` so that a reader (or a power cut) sees either
/// the old file or the new one, never a mix: PATH.tmp.<pid> is written and
/// fsynced, then renamed over PATH, then the directory is fsynced. With
/// `keep_previous`, an existing PATH is first kept as PATH.prev (a hard link
/// renamed into place; a copy of at most kMaxTomlFileBytes where the file
/// system has no hard links). Returns empty on success, else "PATH: what failed".
std::string write_file_atomic(const std::string& path, std::string_view content, bool keep_previous = true);

/// Reads a whole file of at most kMaxTomlFileBytes (read_file.hpp). Returns
/// empty on success, else "PATH: what failed".
std::string read_file(const std::string& path, std::string& out);

} // namespace rfcam::calib
