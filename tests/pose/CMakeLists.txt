# SPDX-License-Identifier: MIT
# Bin picking: distance transforms against brute force, models, matching on synthetic and rendered bins, the CLI.
find_package(nlohmann_json 3 REQUIRED)
rfcam_add_test_suite(rfcam_pose_tests test_chamfer.cpp test_matcher.cpp test_cli_pick.cpp)
target_link_libraries(rfcam_pose_tests PRIVATE rfcam_pipeline_pose rfcam_drivers_rig nlohmann_json::nlohmann_json)
target_include_directories(rfcam_pose_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(rfcam_pose_tests PRIVATE RFCAM_BIN="${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcam>")
add_dependencies(rfcam_pose_tests rfcam)
