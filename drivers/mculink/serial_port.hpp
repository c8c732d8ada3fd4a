// SPDX-License-Identifier: MIT
// Serial port on a real device path (termios, raw 8N1, no flow control, any baud Linux supports).
#pragma once

#include "transport.hpp"

#include <string>

namespace rfcam::mculink {

class SerialPort final : public Transport {
public:
    SerialPort() = default;
    ~SerialPort() override;
    SerialPort(const SerialPort&) = delete;
    SerialPort& operator=(const SerialPort&) = delete;

    // Opens path at baud. 0, or a negative errno with error() saying what failed: -ENOENT if
    // the path does not exist, -EINVAL for a baud the driver refuses, -ENOTTY for a non-tty.
    int open(const std::string& path, uint32_t baud);
    void close();
    bool is_open() const { return fd_ >= 0; }
    const std::string& error() const { return error_; }
    const std::string& path() const { return path_; }
    uint32_t baud() const { return baud_; }

    int write(std::span<const uint8_t> bytes) override;
    int read(std::span<uint8_t> buffer, int timeout_ms) override;
    int reopen() override;
    uint64_t now_ns() const override;

private:
    int fail(int err, const std::string& what);

    int fd_ = -1;
    std::string path_;
    uint32_t baud_ = 0;
    std::string error_;
};

} // namespace rfcam::mculink
