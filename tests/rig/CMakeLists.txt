# SPDX-License-Identifier: MIT
# Virtual rig: physics with known answers, ground truth, scenes, reproducibility, the CLI.
rfcam_add_test_suite(test_rig
  test_physics.cpp
  test_ground_truth.cpp
  test_scenes.cpp
  test_cli.cpp
  test_sensor.cpp
  test_noise_estimate.cpp
)
target_link_libraries(test_rig PRIVATE rfcam_drivers_rig)
# The CLI tests run the built tool.
target_compile_definitions(test_rig PRIVATE RFCAM_TOOL="${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcam>")
add_dependencies(test_rig rfcam)
