# SPDX-License-Identifier: MIT
rfcam_add_test_suite(rfcam_appliance_tests IMAGE_CODECS test_rig_file.cpp test_cli_extract.cpp test_eval.cpp
  test_edge_score.cpp)
target_link_libraries(rfcam_appliance_tests PRIVATE rfcam_appliance_common rfcam_appliance_eval)
target_include_directories(rfcam_appliance_tests PRIVATE ${CMAKE_SOURCE_DIR}/tests)
target_compile_definitions(rfcam_appliance_tests PRIVATE RFCAM_BIN="${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcam>"
  RFCAM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(rfcam_appliance_tests rfcam)
