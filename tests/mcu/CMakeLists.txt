# SPDX-License-Identifier: MIT
# MCU tests: framing, timeline, core + host link on the host HAL, and the firmware under QEMU.
if(NOT TARGET rfcam_mculink)
  return() # drivers/ not configured (RFCAM_PIPELINE_ONLY)
endif()

rfcam_add_test_suite(rfcam_mcu_tests
  test_framing.cpp test_timeline.cpp test_link.cpp test_docs.cpp)
target_link_libraries(rfcam_mcu_tests PRIVATE rfcam_mculink rfcam_mcu_core_host)
target_compile_definitions(rfcam_mcu_tests PRIVATE RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The real firmware ELF under qemu-system-arm. Exit code 77 (skipped) only when qemu or the
# ELF is missing; CI installs both, so there it runs.
find_program(RFCAM_QEMU_SYSTEM_ARM qemu-system-arm)
add_executable(rfcam_mcu_qemu_test test_qemu.cpp)
target_link_libraries(rfcam_mcu_qemu_test PRIVATE rfcam_mculink doctest::doctest rfcam_warnings)
target_compile_definitions(rfcam_mcu_qemu_test PRIVATE
  RFCAM_MCU_FIRMWARE_ELF="${RFCAM_MCU_FIRMWARE_ELF}"
  RFCAM_QEMU_SYSTEM_ARM="${RFCAM_QEMU_SYSTEM_ARM}")
if(TARGET rfcam_mcu_firmware)
  add_dependencies(rfcam_mcu_qemu_test rfcam_mcu_firmware)
endif()
add_test(NAME mcu.qemu_netduinoplus2 COMMAND rfcam_mcu_qemu_test)
# It measures the firmware against wall-clock time: alone, so a busy host cannot starve
# its keep-alives past the MCU's host timeout.
set_tests_properties(mcu.qemu_netduinoplus2 PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 120 RUN_SERIAL TRUE)
