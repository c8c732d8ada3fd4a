# SPDX-License-Identifier: MIT
# Serial console: line splitting, commands against the in-process backend, a whole session over a pty.
if(NOT TARGET rfcam_appliance_console)
  return()
endif()
rfcam_add_test_suite(rfcam_console_tests test_line_reader.cpp test_session.cpp test_pty.cpp)
target_link_libraries(rfcam_console_tests PRIVATE rfcam_appliance_console)
