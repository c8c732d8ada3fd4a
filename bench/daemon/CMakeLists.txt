# SPDX-License-Identifier: MIT
# rfcamd benchmark: fps served at 1024x768 on the virtual rig, pair-to-client latency, daemon RSS.
add_executable(rfcamd-bench daemon_bench.cpp)
target_link_libraries(rfcamd-bench PRIVATE rfcam_appliance_daemon rfcam_warnings)
target_compile_definitions(rfcamd-bench PRIVATE RFCAM_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
