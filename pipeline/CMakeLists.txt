# SPDX-License-Identifier: MIT
# The pipeline: a pure image-processing library (no I/O, no threads of its own).
add_library(rfcam_pipeline
  src/rig.cpp
  src/hsv.cpp
  src/confidence.cpp
  src/directional.cpp
  src/hysteresis.cpp
  src/extractor.cpp
)
target_include_directories(rfcam_pipeline PUBLIC include)
target_link_libraries(rfcam_pipeline PRIVATE rfcam_warnings)

# The Canny baseline wraps OpenCV, so it lives apart from the core library
# (the aarch64 cross build of the core needs no OpenCV).
if(NOT RFCAM_PIPELINE_ONLY)
  add_library(rfcam_pipeline_cv src/canny.cpp)
  target_link_libraries(rfcam_pipeline_cv PUBLIC rfcam_pipeline OpenCV::imgproc PRIVATE rfcam_warnings)
endif()
