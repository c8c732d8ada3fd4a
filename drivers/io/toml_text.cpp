// SPDX-License-Identifier: MIT
// TOML text parsing shared by every configuration file of rfcam.
#include "toml_text.hpp"

#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace rfcam {

std::string parse_toml_text(std::string_view text, const std::string& source_name, toml::table& out) {
    try {
        out = toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
        // The parser quotes what it saw, which may hold a line end or other
        // control bytes: escaped, so the error stays one printable line.
        std::ostringstream os;
        os << source_name << ": line " << e.source().begin.line << ": " << printable(e.description());
        return os.str();
    }
    return {};
}

std::string printable(std::string_view text) {
    std::string out;
    out.reserve(text.size());
    for (unsigned char c : text) {
        if (c >= 0x20 && c < 0x7f) {
            out += static_cast<char>(c);
        } else {
            char hex[8];
            std::snprintf(hex, sizeof hex, "\\x%02x", c);
            out += hex;
        }
    }
    return out;
}

std::string toml_float(double v) {
    char buf[64];
    for (int prec = 6; prec <= 17; ++prec) {
        std::snprintf(buf, sizeof buf, "%.*g", prec, v);
        if (std::strtod(buf, nullptr) == v) break;
    }
    std::string s = buf;
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
}

std::string toml_string(const std::string& s) {
    std::string o = "\"";
    for (char c : s) {
        if (static_cast<unsigned char>(c) < 0x20) continue;
        if (c == '"' || c == '\\') o += '\\';
        o += c;
    }
    return o + "\"";
}

} // namespace rfcam
