# SPDX-License-Identifier: MIT
# rfcam-rig-bench: virtual rig render speed (scene setup and per-frame path).
add_executable(rfcam-rig-bench rig_bench.cpp)
find_package(nlohmann_json 3.11 REQUIRED) # the report
target_link_libraries(rfcam-rig-bench PRIVATE rfcam_drivers_rig rfcam_warnings nlohmann_json::nlohmann_json)
