# SPDX-License-Identifier: MIT
# The virtual rig: a physically based renderer of the LED ring, the scene and the sensor.
add_library(rfcam_drivers_rig
  src/renderer.cpp
  src/patterns.cpp
  src/ground_truth.cpp
  src/scene.cpp
  src/procedural.cpp
  src/capture.cpp
)
target_include_directories(rfcam_drivers_rig PUBLIC include PRIVATE src)
# rfcam_drivers_io: PNG reading for file scenes, rig.toml writing. The renderer
# itself (renderer.cpp, ground_truth.cpp, patterns.cpp) does no I/O.
target_link_libraries(rfcam_drivers_rig PUBLIC rfcam_pipeline PRIVATE rfcam_pipeline_pose rfcam_drivers_io tomlplusplus::tomlplusplus rfcam_warnings)
# Last-resort place to look for ../shared/data/middlebury: beside the source tree.
target_compile_definitions(rfcam_drivers_rig PRIVATE RFCAM_RIG_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
