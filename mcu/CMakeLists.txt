# SPDX-License-Identifier: MIT
# LED controller MCU: portable core for the host (tests, virtual rig) and the STM32F405 firmware.
#
# Two ways in:
#  - from the top-level build (host): libraries rfcam_mcu_protocol and rfcam_mcu_core_host, and
#    the firmware ELF through ExternalProject when arm-none-eabi-gcc is installed;
#  - standalone cross build: cmake -S mcu -B build/fw --toolchain toolchains/arm-none-eabi.cmake
cmake_minimum_required(VERSION 3.25)
set(RFCAM_MCU_FW_MAJOR 0)
set(RFCAM_MCU_FW_MINOR 1)
set(RFCAM_MCU_FW_PATCH 0)

if(CMAKE_CURRENT_SOURCE_DIR STREQUAL CMAKE_SOURCE_DIR)
  project(rfcam_mcu VERSION ${RFCAM_MCU_FW_MAJOR}.${RFCAM_MCU_FW_MINOR}.${RFCAM_MCU_FW_PATCH}
          LANGUAGES C)
  if(NOT CMAKE_SYSTEM_NAME STREQUAL "Generic")
    message(FATAL_ERROR "mcu/ alone is the firmware build: configure it with "
                        "--toolchain toolchains/arm-none-eabi.cmake")
  endif()
  add_subdirectory(boards/stm32f405)
  return()
endif()

set(_fw_version_defs RFCAM_MCU_FW_MAJOR=${RFCAM_MCU_FW_MAJOR}
    RFCAM_MCU_FW_MINOR=${RFCAM_MCU_FW_MINOR} RFCAM_MCU_FW_PATCH=${RFCAM_MCU_FW_PATCH})

# Framing and message layouts: the same C code on both ends of the link.
add_library(rfcam_mcu_protocol STATIC protocol/rfc_frame.c)
target_include_directories(rfcam_mcu_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/protocol)
set_target_properties(rfcam_mcu_protocol PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_link_libraries(rfcam_mcu_protocol PRIVATE rfcam_warnings)

# The firmware core with the host HAL (SimMcu): tests and the virtual rig run this.
add_library(rfcam_mcu_core_host STATIC
  core/rfc_core.c core/rfc_pattern.c core/rfc_timeline.c host/rfc_sim.cpp)
target_include_directories(rfcam_mcu_core_host PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(rfcam_mcu_core_host PUBLIC ${_fw_version_defs})
set_target_properties(rfcam_mcu_core_host PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON
  C_EXTENSIONS OFF POSITION_INDEPENDENT_CODE ON)
target_link_libraries(rfcam_mcu_core_host PUBLIC rfcam_mcu_protocol PRIVATE rfcam_warnings)

# The real firmware, cross-compiled in its own build tree.
find_program(RFCAM_ARM_GCC arm-none-eabi-gcc)
set(RFCAM_MCU_TOOLCHAIN_FILE ${CMAKE_CURRENT_SOURCE_DIR}/../toolchains/arm-none-eabi.cmake
    CACHE FILEPATH "Toolchain for the LED controller firmware")
set(RFCAM_MCU_FIRMWARE_DIR ${CMAKE_CURRENT_BINARY_DIR}/firmware)
set(RFCAM_MCU_FIRMWARE_ELF ${RFCAM_MCU_FIRMWARE_DIR}/boards/stm32f405/rfcam-mcu-stm32f405.elf
    CACHE INTERNAL "Firmware ELF for the QEMU integration test")
option(RFCAM_MCU_FIRMWARE "Build the LED controller firmware when arm-none-eabi-gcc is present" ON)
if(RFCAM_ARM_GCC AND RFCAM_MCU_FIRMWARE)
  include(ExternalProject)
  ExternalProject_Add(rfcam_mcu_firmware
    SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR}
    BINARY_DIR ${RFCAM_MCU_FIRMWARE_DIR}
    # The host's CFLAGS/LDFLAGS (a package build's hardening flags) are not for
    # the MCU: the firmware's own toolchain file sets its flags.
    CMAKE_COMMAND ${CMAKE_COMMAND} -E env --unset=CFLAGS --unset=CXXFLAGS --unset=CPPFLAGS
                  --unset=LDFLAGS --unset=ASFLAGS ${CMAKE_COMMAND}
    CMAKE_ARGS --toolchain ${RFCAM_MCU_TOOLCHAIN_FILE} -DCMAKE_BUILD_TYPE=MinSizeRel
    INSTALL_COMMAND ""
    BUILD_ALWAYS ON
    BUILD_BYPRODUCTS ${RFCAM_MCU_FIRMWARE_ELF})
  set(RFCAM_MCU_HAVE_FIRMWARE ON CACHE INTERNAL "")
  # The firmware is data for the host: the ELF (OpenOCD, gdb) and the raw image.
  install(FILES ${RFCAM_MCU_FIRMWARE_ELF} ${RFCAM_MCU_FIRMWARE_DIR}/boards/stm32f405/rfcam-mcu-stm32f405.bin
          DESTINATION lib/rfcam/firmware)
elseif(NOT RFCAM_MCU_FIRMWARE)
  message(STATUS "rfcam mcu: firmware build off (RFCAM_MCU_FIRMWARE=OFF)")
  set(RFCAM_MCU_HAVE_FIRMWARE OFF CACHE INTERNAL "")
else()
  message(STATUS "rfcam mcu: arm-none-eabi-gcc not found, firmware not built "
                 "(scripts/install-deps installs gcc-arm-none-eabi)")
  set(RFCAM_MCU_HAVE_FIRMWARE OFF CACHE INTERNAL "")
endif()
