# SPDX-License-Identifier: MIT
# The whole product cross-built for the arm64 board (Raspberry Pi OS / Debian 12
# arm64) with Debian's g++-aarch64-linux-gnu against a Debian 12 arm64 sysroot
# that holds every library the appliance links (scripts/arm64-sysroot builds
# it under ~/.cache/rfcam/). Tests run under qemu-aarch64 with that sysroot.
#
# The sysroot: $RFCAM_ARM64_SYSROOT, else the path scripts/arm64-sysroot
# prints (which follows its package list), found again at every configure.
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(CMAKE_C_COMPILER aarch64-linux-gnu-gcc)
set(CMAKE_CXX_COMPILER aarch64-linux-gnu-g++)
if(DEFINED ENV{RFCAM_ARM64_SYSROOT})
  set(_rfcam_sysroot "$ENV{RFCAM_ARM64_SYSROOT}")
else()
  execute_process(COMMAND "${CMAKE_CURRENT_LIST_DIR}/../scripts/arm64-sysroot" --path
                  OUTPUT_VARIABLE _rfcam_sysroot OUTPUT_STRIP_TRAILING_WHITESPACE)
endif()
set(RFCAM_ARM64_SYSROOT "${_rfcam_sysroot}")
if(NOT EXISTS "${RFCAM_ARM64_SYSROOT}/.rfcam-sysroot")
  message(FATAL_ERROR "no arm64 sysroot at '${RFCAM_ARM64_SYSROOT}': run scripts/arm64-sysroot (it builds one)")
endif()
foreach(_rfcam_probe usr/lib/aarch64-linux-gnu/libc.so usr/include/opencv4/opencv2/core.hpp
                    usr/lib/aarch64-linux-gnu/pkgconfig/libcamera.pc)
  if(NOT EXISTS "${RFCAM_ARM64_SYSROOT}/${_rfcam_probe}")
    message(FATAL_ERROR "arm64 sysroot '${RFCAM_ARM64_SYSROOT}' is broken (no ${_rfcam_probe}): "
                        "rm -rf '${RFCAM_ARM64_SYSROOT}' && scripts/arm64-sysroot")
  endif()
endforeach()
find_program(_rfcam_qemu_aarch64 qemu-aarch64)
if(NOT _rfcam_qemu_aarch64)
  message(WARNING "qemu-aarch64 is missing, so this build's tests cannot run: apt-get install qemu-user (scripts/install-deps)")
endif()
set(RFCAM_ARM64_SYSROOT "${RFCAM_ARM64_SYSROOT}" CACHE PATH "Debian 12 arm64 sysroot (scripts/arm64-sysroot)" FORCE)
set(CMAKE_SYSROOT "${RFCAM_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH "${RFCAM_ARM64_SYSROOT}")
set(CMAKE_FIND_ROOT_PATH_MODE_PROGRAM NEVER)
set(CMAKE_FIND_ROOT_PATH_MODE_LIBRARY ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_INCLUDE ONLY)
set(CMAKE_FIND_ROOT_PATH_MODE_PACKAGE ONLY)
set(CMAKE_LIBRARY_ARCHITECTURE aarch64-linux-gnu)
# pkg-config (libcamera, libgpiod, libsystemd) reads the sysroot's .pc files.
set(ENV{PKG_CONFIG_DIR} "")
set(ENV{PKG_CONFIG_LIBDIR} "${RFCAM_ARM64_SYSROOT}/usr/lib/aarch64-linux-gnu/pkgconfig:${RFCAM_ARM64_SYSROOT}/usr/share/pkgconfig")
set(ENV{PKG_CONFIG_SYSROOT_DIR} "${RFCAM_ARM64_SYSROOT}")
set(CMAKE_CROSSCOMPILING_EMULATOR qemu-aarch64 -L "${RFCAM_ARM64_SYSROOT}")
