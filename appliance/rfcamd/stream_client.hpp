// SPDX-License-Identifier: MIT
// A blocking client of the stream protocol (rfcam get/stream/status, tests, benchmarks).
#pragma once

#include "protocol.hpp"

#include <cstdint>
#include <string>
#include <vector>

namespace rfcam::proto {

struct Message {
    Header header;
    std::vector<std::uint8_t> payload;
};

class StreamClient {
public:
    StreamClient() = default;
    ~StreamClient();
    StreamClient(const StreamClient&) = delete;
    StreamClient& operator=(const StreamClient&) = delete;

    /// Connects (IPv4 address or host name). Empty on success, else what failed.
    std::string connect(const std::string& host, int port, int timeout_ms = 3000);
    void close();
    /// Sends one request; returns its request id (0 on failure, see error()).
    std::uint32_t send(std::uint16_t type, const std::vector<std::uint8_t>& payload = {});
    /// Reads the next whole message, waiting up to timeout_ms. Empty on success.
    std::string read(Message& out, int timeout_ms);
    /// HELLO with a token (only needed when the server has one).
    std::string hello(const std::string& token, int timeout_ms = 3000);
    /// GET_INFO / GET_STATUS / GET_POSES: the JSON text. On an ERROR reply
    /// `error_code` (when given) gets its code, else 0.
    std::string request_json(std::uint16_t type, std::string& json, int timeout_ms = 3000,
                             std::uint16_t* error_code = nullptr);
    [[nodiscard]] int fd() const { return fd_; }
    [[nodiscard]] const std::string& error() const { return error_; }

    /// Formats an ERROR message's payload ("busy: too many clients").
    static std::string describe_error(const Message& m);

private:
    int fd_ = -1;
    std::uint32_t next_id_ = 1;
    std::string error_;
};

/// The first number stored under "key" at any depth of a JSON document (parsed), or
/// `fallback` (no such number, or not JSON).
double json_number(const std::string& json, const std::string& key, double fallback = 0.0);
/// Every number stored under "key" at any depth, in document order (e.g. each LED's
/// "hue_deg" in INFO); empty when there is none or the text is not JSON.
std::vector<double> json_numbers(const std::string& json, const std::string& key);

} // namespace rfcam::proto
