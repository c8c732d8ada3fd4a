# SPDX-License-Identifier: MIT
# rfcamd benchmark: fps served at 1024x768 on the virtual rig, pair-to-client latency, daemon RSS.
add_executable(rfcamd-bench daemon_bench.cpp)
find_package(nlohmann_json 3.11 REQUIRED) # the report
target_link_libraries(rfcamd-bench PRIVATE rfcam_appliance_daemon rfcam_warnings nlohmann_json::nlohmann_json)
target_compile_definitions(rfcamd-bench PRIVATE RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  RFCAMD_PATH="$<TARGET_FILE:rfcamd>") # --replay-memory runs the daemon binary itself
target_link_libraries(rfcamd-bench PRIVATE rfcam_drivers_io rfcam_drivers_rig)
add_dependencies(rfcamd-bench rfcamd)
