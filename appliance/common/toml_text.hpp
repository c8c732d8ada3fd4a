// SPDX-License-Identifier: MIT
// Parsing TOML text into a table with a one-line error naming the source and line.
#pragma once

#include <string>
#include <string_view>
#include <toml++/toml.h>

namespace rfcam {

/// Parses `text`; returns empty on success, else "SOURCE: line N: problem".
std::string parse_toml_text(std::string_view text, const std::string& source_name, toml::table& out);

} // namespace rfcam
