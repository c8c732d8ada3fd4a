# SPDX-License-Identifier: MIT
# Benchmarks: plain executables printing one JSON object each.
if(NOT RFCAM_PIPELINE_ONLY)
  add_subdirectory(rig)
endif()
