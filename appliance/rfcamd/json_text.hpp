// SPDX-License-Identifier: MIT
// JSON documents of the protocol (INFO, STATUS) as text: nlohmann-json's values and escaping, laid out
// on one line as the protocol has always sent them ("key": value, "key": value), so that clients that
// read them by key, not only JSON parsers, keep working.
#pragma once

#include <nlohmann/json.hpp>

#include <string>

namespace rfcam::daemon {

inline void json_text_append(const nlohmann::ordered_json& j, std::string& out) {
    using json = nlohmann::ordered_json;
    if (j.is_object()) {
        out += '{';
        bool first = true;
        for (const auto& [k, v] : j.items()) {
            if (!first) out += ", ";
            first = false;
            out += json(k).dump(-1, ' ', false, json::error_handler_t::replace);
            out += ": ";
            json_text_append(v, out);
        }
        out += '}';
    } else if (j.is_array()) {
        out += '[';
        for (std::size_t i = 0; i < j.size(); ++i) {
            if (i) out += ", ";
            json_text_append(j[i], out);
        }
        out += ']';
    } else {
        out += j.dump(-1, ' ', false, json::error_handler_t::replace); // invalid UTF-8 becomes U+FFFD
    }
}

/// One line, ", " and ": " between items.
inline std::string json_text(const nlohmann::ordered_json& j) {
    std::string out;
    json_text_append(j, out);
    return out;
}

} // namespace rfcam::daemon
