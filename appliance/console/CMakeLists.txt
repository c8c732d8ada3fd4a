# SPDX-License-Identifier: MIT
# The serial console: transport-agnostic session, termios/poll transport, and an in-process backend.
add_library(rfcam_appliance_console
  line_reader.cpp
  console_session.cpp
  serial_console.cpp
  sim_console_backend.cpp
)
target_include_directories(rfcam_appliance_console PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(rfcam_appliance_console
  PUBLIC rfcam_appliance_calibration rfcam_drivers_mculink rfcam_mcu_core_host Threads::Threads
  PRIVATE rfcam_appliance_common rfcam_warnings)
