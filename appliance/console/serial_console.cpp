// SPDX-License-Identifier: MIT
// The console on a tty (UART, USB gadget serial, a pty in tests): termios, poll(), reconnect after hangup.
#include "serial_console.hpp"

#include <cerrno>
#include <chrono>
#include <cstring>
#include <fcntl.h>
#include <poll.h>
#include <sys/stat.h>
#include <termios.h>
#include <unistd.h>

namespace rfcam::console {

namespace {

speed_t speed_of(int baud) {
    switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    default: return B115200;
    }
}

} // namespace

SerialConsole::SerialConsole(ConsoleBackend& backend, Options options)
    : backend_(backend), options_(std::move(options)) {
    session_ = std::make_unique<ConsoleSession>(
        backend_, [this](std::string_view t) { enqueue(t); }, options_.session);
}

SerialConsole::~SerialConsole() { stop(); }

SerialConsole::Counters SerialConsole::counters() const {
    std::lock_guard lock(mutex_);
    return counters_;
}

std::string SerialConsole::last_error() const {
    std::lock_guard lock(mutex_);
    return last_error_;
}

std::string SerialConsole::open_port() {
    const std::string& p = options_.path;
    struct stat st {};
    if (p.empty()) return "console: no tty path configured";
    if (::stat(p.c_str(), &st) != 0) return "console: " + p + ": " + std::strerror(errno) + " (is the serial device present?)";
    const int fd = ::open(p.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) return "console: cannot open " + p + ": " + std::strerror(errno);
    if (!::isatty(fd)) {
        ::close(fd);
        return "console: " + p + " is not a tty";
    }
    termios t{};
    if (::tcgetattr(fd, &t) == 0) {
        ::cfmakeraw(&t); // bytes as they come: the session splits lines and echoes itself
        t.c_cflag |= CLOCAL | CREAD;
        t.c_cc[VMIN] = 0;
        t.c_cc[VTIME] = 0;
        ::cfsetispeed(&t, speed_of(options_.baud));
        ::cfsetospeed(&t, speed_of(options_.baud));
        ::tcsetattr(fd, TCSANOW, &t);
    }
    fd_ = fd;
    return {};
}

void SerialConsole::close_port() {
    const int fd = fd_.exchange(-1);
    if (fd >= 0) ::close(fd);
}

std::string SerialConsole::start() {
    if (thread_.joinable()) return "console: already running";
    if (auto e = open_port(); !e.empty()) return e;
    if (::pipe2(wake_, O_NONBLOCK | O_CLOEXEC) != 0) {
        close_port();
        return std::string("console: pipe: ") + std::strerror(errno);
    }
    stop_ = false;
    session_->greet();
    thread_ = std::thread([this] { loop(); });
    return {};
}

void SerialConsole::stop() {
    if (!thread_.joinable()) return;
    stop_ = true;
    wake();
    thread_.join();
    session_.reset(); // cancels and joins a running calibration
    session_ = std::make_unique<ConsoleSession>(
        backend_, [this](std::string_view t) { enqueue(t); }, options_.session);
    close_port();
    for (int& f : wake_) {
        if (f >= 0) ::close(f);
        f = -1;
    }
}

void SerialConsole::wake() {
    if (wake_[1] >= 0) {
        const char b = 1;
        [[maybe_unused]] ssize_t n = ::write(wake_[1], &b, 1); // a full pipe is already a wake-up
    }
}

void SerialConsole::enqueue(std::string_view text) {
    {
        std::lock_guard lock(mutex_);
        if (queue_.size() + text.size() > options_.max_queued_output) {
            counters_.output_dropped += text.size();
            return;
        }
        queue_.append(text);
    }
    wake();
}

void SerialConsole::loop() {
    char buf[512];
    auto last_try = std::chrono::steady_clock::now();
    while (!stop_) {
        const int fd = fd_.load();
        if (fd < 0) {
            // Hung up: retry the path until the device is back, reading the
            // wake-up pipe so stop() is immediate.
            pollfd w{wake_[0], POLLIN, 0};
            ::poll(&w, 1, options_.reopen_ms);
            while (::read(wake_[0], buf, sizeof buf) > 0) {}
            if (stop_) break;
            if (std::chrono::steady_clock::now() - last_try < std::chrono::milliseconds(options_.reopen_ms)) continue;
            last_try = std::chrono::steady_clock::now();
            if (auto e = open_port(); e.empty()) {
                std::lock_guard lock(mutex_);
                ++counters_.reopens;
                queue_.clear(); // output meant for the old connection
            } else {
                std::lock_guard lock(mutex_);
                last_error_ = e;
                continue;
            }
            session_->reset_input();
            session_->greet();
            continue;
        }
        bool have_out;
        {
            std::lock_guard lock(mutex_);
            have_out = !queue_.empty();
        }
        pollfd p[2] = {{fd, static_cast<short>(POLLIN | (have_out ? POLLOUT : 0)), 0}, {wake_[0], POLLIN, 0}};
        if (::poll(p, 2, 250) < 0) {
            if (errno == EINTR) continue;
            break;
        }
        if (p[1].revents & POLLIN)
            while (::read(wake_[0], buf, sizeof buf) > 0) {}
        bool hangup = (p[0].revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
        if (p[0].revents & POLLIN) {
            const ssize_t n = ::read(fd, buf, sizeof buf);
            if (n > 0) {
                {
                    std::lock_guard lock(mutex_);
                    counters_.bytes_in += static_cast<std::uint64_t>(n);
                }
                session_->feed(std::string_view(buf, static_cast<std::size_t>(n)));
                if (session_->quit_requested()) {
                    session_->clear_quit();
                    session_->reset_input();
                    session_->greet(); // a new session on the same line
                }
                hangup = false;
            } else if (n == 0 || (errno != EAGAIN && errno != EINTR)) {
                hangup = true;
            }
        }
        if (!hangup && (p[0].revents & POLLOUT)) {
            std::string chunk;
            {
                std::lock_guard lock(mutex_);
                chunk = queue_.substr(0, 4096);
            }
            const ssize_t n = ::write(fd, chunk.data(), chunk.size());
            if (n > 0) {
                std::lock_guard lock(mutex_);
                queue_.erase(0, static_cast<std::size_t>(n));
                counters_.bytes_out += static_cast<std::uint64_t>(n);
            } else if (n < 0 && errno != EAGAIN && errno != EINTR) {
                hangup = true;
            }
        }
        if (hangup) {
            close_port();
            session_->reset_input();
            std::lock_guard lock(mutex_);
            ++counters_.hangups;
            last_try = std::chrono::steady_clock::now();
        }
    }
}

} // namespace rfcam::console
