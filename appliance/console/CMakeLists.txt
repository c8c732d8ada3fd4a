# SPDX-License-Identifier: MIT
# The serial console: transport-agnostic session, termios/poll transport, and an in-process backend.
add_library(rfcam_console
  line_reader.cpp
  console_session.cpp
  serial_console.cpp
  sim_console_backend.cpp
)
target_include_directories(rfcam_console PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(Threads REQUIRED)
target_link_libraries(rfcam_console
  PUBLIC rfcam_calibration rfcam_mculink rfcam_mcu_core_host Threads::Threads
  PRIVATE rfcam_common rfcam_warnings)
