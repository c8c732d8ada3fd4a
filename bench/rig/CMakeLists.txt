# SPDX-License-Identifier: MIT
# rfcam-rig-bench: virtual rig render speed (scene setup and per-frame path).
add_executable(rfcam-rig-bench rig_bench.cpp)
target_link_libraries(rfcam-rig-bench PRIVATE rfcam_drivers_rig rfcam_warnings)
