# SPDX-License-Identifier: MIT
# Benchmarks: plain executables printing one JSON object each.
add_subdirectory(pipeline)
if(NOT RFCAM_PIPELINE_ONLY)
  add_subdirectory(rig)
endif()
if(NOT RFCAM_PIPELINE_ONLY AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/daemon/CMakeLists.txt)
  add_subdirectory(daemon)
endif()
