# SPDX-License-Identifier: MIT
# LED color calibration: response sweeps, Eigen fits, bounded duty solve, calibration file.
find_package(Eigen3 REQUIRED)
add_library(rfcam_appliance_calibration
  atomic_file.cpp
  response_model.cpp
  calibration.cpp
  calibration_file.cpp
  virtual_calibration_rig.cpp
)
target_include_directories(rfcam_appliance_calibration PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
# rfcam_mcu_protocol: the 12-bit duty scale and the channel count of the MCU table.
target_link_libraries(rfcam_appliance_calibration
  PUBLIC rfcam_pipeline rfcam_drivers_rig rfcam_mcu_protocol
  PRIVATE rfcam_appliance_common Eigen3::Eigen tomlplusplus::tomlplusplus rfcam_warnings)
