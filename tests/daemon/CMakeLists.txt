# SPDX-License-Identifier: MIT
# rfcamd: configuration, pairing, drivers, stream server, end to end on the virtual rig, systemd unit.
rfcam_add_test_suite(rfcam-test-daemon IMAGE_CODECS
  test_config.cpp test_pairing.cpp test_drivers.cpp test_server.cpp test_e2e.cpp test_systemd.cpp test_console.cpp
  test_replay.cpp test_recovery.cpp test_fairness.cpp test_http.cpp test_picking.cpp)
find_package(nlohmann_json 3.11 REQUIRED) # test_http.cpp parses STATUS and INFO
target_link_libraries(rfcam-test-daemon PRIVATE rfcam_appliance_daemon rfcam_drivers_rig rfcam_appliance_calibration
  OpenCV::imgcodecs nlohmann_json::nlohmann_json)
target_compile_definitions(rfcam-test-daemon PRIVATE
  RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" RFCAMD_PATH="$<TARGET_FILE:rfcamd>"
  RFCAMD_CMD="${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcamd>"
  RFCAM_BIN="${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcam>") # test_picking.cpp: rfcam get --poses
add_dependencies(rfcam-test-daemon rfcamd rfcam)

# cmake --install into a temporary prefix, checked file by file.
add_test(NAME "install: binaries - unit - sysusers - tmpfiles - udev - config"
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/install_test.sh ${CMAKE_BINARY_DIR} ${CMAKE_CROSSCOMPILING_EMULATOR})

# The Python client (clients/python/rfcam_client.py): get_poses() against a scripted server and the built rfcamd.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME "python client: get_poses - scripted server and rfcamd with picking on and off"
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/test_python_client.py
                   "${RFCAM_TEST_EXEC_PREFIX}$<TARGET_FILE:rfcamd>" ${PROJECT_SOURCE_DIR})
endif()
