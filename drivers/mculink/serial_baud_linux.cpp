// SPDX-License-Identifier: MIT
// Arbitrary baud rates through Linux termios2 (BOTHER), kept apart from <termios.h>.
#include <asm/termbits.h>
#include <cerrno>
#include <cstdint>
#include <sys/ioctl.h>

namespace rfcam::mculink {

int serial_set_custom_baud(int fd, uint32_t baud) {
    struct termios2 tio {};
    if (::ioctl(fd, TCGETS2, &tio) != 0) return -errno;
    tio.c_cflag &= ~static_cast<tcflag_t>(CBAUD);
    tio.c_cflag |= BOTHER;
    tio.c_ispeed = baud;
    tio.c_ospeed = baud;
    if (::ioctl(fd, TCSETS2, &tio) != 0) return -errno;
    if (::ioctl(fd, TCGETS2, &tio) != 0) return -errno;
    // Drivers round to what their divider can do; more than 3 % off would garble bytes.
    uint32_t got = tio.c_ospeed;
    uint32_t diff = got > baud ? got - baud : baud - got;
    if (diff * 100u > baud * 3u) return -EINVAL;
    return 0;
}

} // namespace rfcam::mculink
