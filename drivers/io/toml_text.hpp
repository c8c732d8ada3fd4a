// SPDX-License-Identifier: MIT
// Parsing TOML text into a table with a one-line error naming the source and line.
#pragma once

#include <string>
#include <string_view>
#include <toml++/toml.h>

namespace rfcam {

/// Parses `text`; returns empty on success, else "SOURCE: line N: problem".
std::string parse_toml_text(std::string_view text, const std::string& source_name, toml::table& out);

/// The shortest decimal text that reads back to exactly `v`, always with a
/// '.' or an exponent so that TOML keeps it a float.
/// `text` with every byte outside printable ASCII as \xHH: user text
/// quoted in a one-line error stays one printable line.
std::string printable(std::string_view text);

std::string toml_float(double v);

/// A TOML basic string: quotes and backslashes escaped, control characters dropped.
std::string toml_string(const std::string& s);

} // namespace rfcam
