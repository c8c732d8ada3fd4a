// SPDX-License-Identifier: MIT
// Serial port on a real device path (termios, raw 8N1, no flow control, any baud Linux supports).
#include "serial_port.hpp"

#include <cerrno>
#include <cstring>
#include <ctime>
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

namespace rfcam::mculink {

// Non-standard rates go through termios2 (BOTHER); that header clashes with <termios.h>, so
// it lives in its own translation unit.
int serial_set_custom_baud(int fd, uint32_t baud);

namespace {

speed_t standard_speed(uint32_t baud) {
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 500000: return B500000;
    case 576000: return B576000;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 1152000: return B1152000;
    case 1500000: return B1500000;
    case 2000000: return B2000000;
    case 2500000: return B2500000;
    case 3000000: return B3000000;
    case 3500000: return B3500000;
    case 4000000: return B4000000;
    default: return B0;
    }
}

} // namespace

SerialPort::~SerialPort() { close(); }

int SerialPort::fail(int err, const std::string& what) {
    error_ = "serial port " + path_ + ": " + what + " (" + std::strerror(err) + ")";
    if (fd_ >= 0) {
        ::close(fd_);
        fd_ = -1;
    }
    return -err;
}

int SerialPort::open(const std::string& path, uint32_t baud) {
    close();
    path_ = path;
    baud_ = baud;
    error_.clear();
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0) {
        int err = errno;
        return fail(err, err == ENOENT ? "does not exist" : "cannot stat");
    }
    fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd_ < 0) return fail(errno, "cannot open");
    if (!::isatty(fd_)) return fail(ENOTTY, "is not a terminal device");
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) return fail(errno, "tcgetattr failed");
    ::cfmakeraw(&tio);
    tio.c_cflag |= CLOCAL | CREAD;
    tio.c_cflag &= ~(CSTOPB | PARENB | CRTSCTS);
    tio.c_iflag &= ~(IXON | IXOFF | IXANY);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    speed_t sp = standard_speed(baud);
    if (sp != B0) {
        ::cfsetispeed(&tio, sp);
        ::cfsetospeed(&tio, sp);
    }
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) return fail(errno, "tcsetattr failed");
    if (sp == B0) {
        int r = serial_set_custom_baud(fd_, baud);
        if (r < 0) return fail(-r, "baud " + std::to_string(baud) + " not supported");
    }
    ::tcflush(fd_, TCIOFLUSH);
    return 0;
}

void SerialPort::close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
}

int SerialPort::reopen() {
    if (path_.empty()) return -EINVAL;
    return open(std::string(path_), baud_);
}

int SerialPort::write(std::span<const uint8_t> bytes) {
    if (fd_ < 0) return -EBADF;
    size_t done = 0;
    while (done < bytes.size()) {
        ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
        if (n > 0) {
            done += static_cast<size_t>(n);
            continue;
        }
        if (n < 0 && errno == EINTR) continue;
        if (n < 0 && errno == EAGAIN) {
            pollfd p{fd_, POLLOUT, 0};
            if (::poll(&p, 1, 1000) <= 0) return fail(ETIMEDOUT, "write stalled");
            continue;
        }
        return fail(errno, "write failed");
    }
    return 0;
}

int SerialPort::read(std::span<uint8_t> buffer, int timeout_ms) {
    if (fd_ < 0) return -EBADF;
    pollfd p{fd_, POLLIN, 0};
    int r = ::poll(&p, 1, timeout_ms);
    if (r < 0) return errno == EINTR ? 0 : -errno;
    if (r == 0) return 0;
    if (p.revents & (POLLERR | POLLNVAL)) return fail(EIO, "device error");
    ssize_t n = ::read(fd_, buffer.data(), buffer.size());
    if (n < 0) {
        if (errno == EAGAIN || errno == EINTR) return 0;
        return fail(errno, "read failed");
    }
    // POLLHUP with nothing to read: the other side is gone (USB unplugged, emulator exited).
    if (n == 0 && (p.revents & POLLHUP)) {
        ::usleep(static_cast<useconds_t>(timeout_ms > 0 ? (timeout_ms < 20 ? timeout_ms : 20) : 0) * 1000u);
        return 0;
    }
    return static_cast<int>(n);
}

uint64_t SerialPort::now_ns() const {
    timespec ts{};
    ::clock_gettime(CLOCK_BOOTTIME, &ts);
    return static_cast<uint64_t>(ts.tv_sec) * 1'000'000'000u + static_cast<uint64_t>(ts.tv_nsec);
}

} // namespace rfcam::mculink
