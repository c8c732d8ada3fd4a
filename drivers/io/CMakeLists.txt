# SPDX-License-Identifier: MIT
# File formats the drivers and the appliance share: PNG/image I/O with size
# limits, the rig file (rig.toml) and TOML value helpers. Below both layers,
# so that no driver includes a folder of the appliance.
add_library(rfcam_drivers_io STATIC
  image_io.cpp
  rig_file.cpp
  toml_text.cpp
)
target_include_directories(rfcam_drivers_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(PNG REQUIRED)
target_link_libraries(rfcam_drivers_io PUBLIC rfcam_pipeline OpenCV::imgcodecs tomlplusplus::tomlplusplus
  PRIVATE PNG::PNG OpenCV::imgproc rfcam_warnings)
