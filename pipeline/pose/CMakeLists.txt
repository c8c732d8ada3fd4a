# SPDX-License-Identifier: MIT
# Bin picking: part models, line fitting, directional chamfer matching (below the appliance, no OpenCV).
add_library(rfcam_pipeline_pose
  src/geometry.cpp
  src/model.cpp
  src/chamfer.cpp
  src/matcher.cpp
)
target_include_directories(rfcam_pipeline_pose PUBLIC include)
target_link_libraries(rfcam_pipeline_pose PUBLIC rfcam_pipeline PRIVATE rfcam_warnings)
