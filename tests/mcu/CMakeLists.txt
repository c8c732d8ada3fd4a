# SPDX-License-Identifier: MIT
# MCU tests: framing, timeline, core + host link on the host HAL, and the firmware under QEMU.
if(NOT TARGET rfcam_drivers_mculink)
  return() # drivers/ not configured (RFCAM_PIPELINE_ONLY)
endif()

rfcam_add_test_suite(rfcam_mcu_tests
  test_framing.cpp test_timeline.cpp test_link.cpp test_docs.cpp)
target_link_libraries(rfcam_mcu_tests PRIVATE rfcam_drivers_mculink rfcam_mcu_core_host)
target_compile_definitions(rfcam_mcu_tests PRIVATE RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# The real firmware ELF under qemu-system-arm. Exit code 77 (skipped) only when qemu or the
# ELF is missing; CI installs both, so there it runs.
find_program(RFCAM_QEMU_SYSTEM_ARM qemu-system-arm)
add_executable(rfcam_mcu_qemu_test test_qemu.cpp)
target_link_libraries(rfcam_mcu_qemu_test PRIVATE rfcam_drivers_mculink doctest::doctest rfcam_warnings)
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

# The same ELF under -icount (guest time counted in instructions, so its timing is
# deterministic), USART1 on TCP with nodelay: the shortest periods, PING round trips, exact
# grid and host-silence timing.
add_executable(rfcam_mcu_qemu_icount_test test_qemu_icount.cpp)
target_link_libraries(rfcam_mcu_qemu_icount_test PRIVATE rfcam_drivers_mculink rfcam_mcu_core_host
  doctest::doctest rfcam_warnings)
target_compile_definitions(rfcam_mcu_qemu_icount_test PRIVATE
  RFCAM_MCU_FIRMWARE_ELF="${RFCAM_MCU_FIRMWARE_ELF}"
  RFCAM_QEMU_SYSTEM_ARM="${RFCAM_QEMU_SYSTEM_ARM}")
if(TARGET rfcam_mcu_firmware)
  add_dependencies(rfcam_mcu_qemu_icount_test rfcam_mcu_firmware)
endif()
add_test(NAME mcu.qemu_icount COMMAND rfcam_mcu_qemu_icount_test)
set_tests_properties(mcu.qemu_icount PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 60 RUN_SERIAL TRUE)

# rfcamd's LedController on the firmware core paced by the host clock. Built from its sources
# (not rfcam_appliance_daemon) so it needs only the drivers it uses.
if(TARGET rfcam_drivers_camera AND TARGET rfcam_drivers_rig AND TARGET rfcam_drivers_gpio)
  set(_rfcamd ${PROJECT_SOURCE_DIR}/appliance/rfcamd)
  rfcam_add_test_suite(rfcam_mcu_led_tests test_led_controller.cpp
    ${_rfcamd}/led_controller.cpp ${_rfcamd}/pairing.cpp ${_rfcamd}/log.cpp)
  # rfcam_drivers_camera: its headers only (the clock, config.hpp's virtual rig settings).
  target_include_directories(rfcam_mcu_led_tests PRIVATE ${_rfcamd}
    $<TARGET_PROPERTY:rfcam_drivers_camera,INTERFACE_INCLUDE_DIRECTORIES>)
  target_link_libraries(rfcam_mcu_led_tests PRIVATE rfcam_drivers_mculink rfcam_mcu_core_host rfcam_drivers_gpio
    rfcam_drivers_rig rfcam_appliance_common rfcam_pipeline)
endif()
