# SPDX-License-Identifier: MIT
# The appliance: shared configuration/file code, the rfcam tool (and later rfcamd).
add_library(rfcam_common
  common/rig_file.cpp
  common/image_io.cpp
  common/edge_vis.cpp
  common/edge_score.cpp
  common/toml_text.cpp
)
target_include_directories(rfcam_common PUBLIC common)
find_package(PNG REQUIRED)
target_link_libraries(rfcam_common PUBLIC rfcam_pipeline OpenCV::imgcodecs tomlplusplus::tomlplusplus
  PRIVATE PNG::PNG rfcam_warnings)

# The evaluation harness (rfcam eval): virtual-rig suites scored against ground truth.
add_library(rfcam_eval eval/eval.cpp)
target_include_directories(rfcam_eval PUBLIC eval)
target_link_libraries(rfcam_eval PUBLIC rfcam_common rfcam_rig rfcam_pipeline_cv PRIVATE rfcam_warnings)

# One source file per subcommand of `rfcam` (commands.hpp lists them).
file(GLOB RFCAM_TOOL_SOURCES CONFIGURE_DEPENDS rfcam/*.cpp)
add_executable(rfcam ${RFCAM_TOOL_SOURCES})
target_link_libraries(rfcam PRIVATE rfcam_common rfcam_eval rfcam_pipeline_cv CLI11::CLI11 rfcam_warnings)
if(TARGET rfcam_rig)
  target_link_libraries(rfcam PRIVATE rfcam_rig)
endif()
# The daemon and its serial console / calibration (each folder adds its targets).
foreach(part rfcamd calibration console)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
