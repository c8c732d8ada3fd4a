# SPDX-License-Identifier: MIT
# Host link to the LED controller MCU: serial port, protocol client, simulated-MCU transport.
add_library(rfcam_drivers_mculink STATIC
  serial_port.cpp serial_baud_linux.cpp mcu_link.cpp sim_transport.cpp)
target_include_directories(rfcam_drivers_mculink PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rfcam_drivers_mculink PUBLIC rfcam_mcu_protocol rfcam_mcu_core_host
  PRIVATE rfcam_warnings)
