// SPDX-License-Identifier: MIT
// Shared by the tests that boot the real firmware ELF under qemu-system-arm:
// which ELF, and a main() that skips (CTest's 77) when QEMU or the ELF is absent.
// Needs RFCAM_MCU_FIRMWARE_ELF and RFCAM_QEMU_SYSTEM_ARM (tests/mcu/CMakeLists.txt).
#pragma once

#include <doctest/doctest.h>

#include <cstdio>
#include <cstdlib>
#include <string>
#include <unistd.h>

namespace rfcam::mcutest {

// RFCAM_MCU_ELF=path runs another firmware build.
inline std::string elf_path() {
    const char* e = std::getenv("RFCAM_MCU_ELF");
    return e && *e ? e : RFCAM_MCU_FIRMWARE_ELF;
}

inline int qemu_test_main(int argc, char** argv) {
    const std::string qemu = RFCAM_QEMU_SYSTEM_ARM, elf = elf_path();
    if (qemu.empty() || ::access(qemu.c_str(), X_OK) != 0) {
        std::printf("SKIPPED: qemu-system-arm not found (apt-get install qemu-system-arm)\n");
        return 77;
    }
    if (elf.empty() || ::access(elf.c_str(), R_OK) != 0) {
        std::printf("SKIPPED: firmware ELF %s not built (needs gcc-arm-none-eabi)\n", elf.c_str());
        return 77;
    }
    doctest::Context ctx(argc, argv);
    return ctx.run();
}

} // namespace rfcam::mcutest
