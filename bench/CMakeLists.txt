# SPDX-License-Identifier: MIT
# Benchmarks: plain executables printing one JSON object each.
add_subdirectory(pipeline)
if(NOT RFCAM_PIPELINE_ONLY)
  add_subdirectory(rig)
endif()
