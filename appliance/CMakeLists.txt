# SPDX-License-Identifier: MIT
# The appliance: edge pictures and scoring shared by its programs, the rfcam tool (and later rfcamd).
add_library(rfcam_appliance_common
  common/edge_vis.cpp
  common/edge_score.cpp
)
target_include_directories(rfcam_appliance_common PUBLIC common)
target_link_libraries(rfcam_appliance_common PUBLIC rfcam_pipeline rfcam_drivers_io
  PRIVATE rfcam_warnings)

# The evaluation harness (rfcam eval): virtual-rig suites scored against ground truth.
add_library(rfcam_appliance_eval eval/eval.cpp eval/picking_eval.cpp)
target_include_directories(rfcam_appliance_eval PUBLIC eval)
find_package(nlohmann_json 3 REQUIRED)
target_link_libraries(rfcam_appliance_eval PUBLIC rfcam_appliance_common rfcam_drivers_rig rfcam_pipeline_cv rfcam_pipeline_pose
  PRIVATE nlohmann_json::nlohmann_json rfcam_warnings)

# One source file per subcommand of `rfcam` (commands.hpp lists them).
file(GLOB RFCAM_TOOL_SOURCES CONFIGURE_DEPENDS rfcam/*.cpp)
add_executable(rfcam ${RFCAM_TOOL_SOURCES})
target_link_libraries(rfcam PRIVATE rfcam_appliance_common rfcam_appliance_eval rfcam_pipeline_cv rfcam_drivers_io_cv CLI11::CLI11 rfcam_warnings)
target_link_libraries(rfcam PRIVATE nlohmann_json::nlohmann_json) # rfcam pick: poses.json
if(TARGET rfcam_drivers_rig)
  target_link_libraries(rfcam PRIVATE rfcam_drivers_rig)
endif()
# The daemon and its serial console / calibration (each folder adds its targets).
foreach(part rfcamd calibration console)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
