# SPDX-License-Identifier: MIT
# Calibration: fit and solve with known answers, the whole routine on the virtual rig, refusals, the file.
if(NOT TARGET rfcam_appliance_calibration)
  return()
endif()
# COST: "two-shot F1 after calibration ..." takes 70 s under qemu-aarch64; started first.
rfcam_add_test_suite(rfcam_calibration_tests COST 10
  test_response_model.cpp
  test_calibration_routine.cpp
  test_calibration_file.cpp
  test_noise_curve.cpp
)
target_link_libraries(rfcam_calibration_tests PRIVATE rfcam_appliance_calibration rfcam_appliance_eval rfcam_drivers_mculink rfcam_mcu_core_host)
target_compile_definitions(rfcam_calibration_tests PRIVATE RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
