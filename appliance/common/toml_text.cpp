// SPDX-License-Identifier: MIT
// TOML text parsing shared by every configuration file of rfcam.
#include "toml_text.hpp"

#include <sstream>

namespace rfcam {

std::string parse_toml_text(std::string_view text, const std::string& source_name, toml::table& out) {
    try {
        out = toml::parse(text, source_name);
    } catch (const toml::parse_error& e) {
        std::ostringstream os;
        os << source_name << ": line " << e.source().begin.line << ": " << e.description();
        return os.str();
    }
    return {};
}

} // namespace rfcam
