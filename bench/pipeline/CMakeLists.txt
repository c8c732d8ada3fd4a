# SPDX-License-Identifier: MIT
# rfcam-bench: reference vs fast extractors vs OpenCV Canny on the same frames.
add_executable(rfcam-bench bench_pipeline.cpp vector_probe.cpp)
target_link_libraries(rfcam-bench PRIVATE rfcam_pipeline rfcam_warnings)
target_include_directories(rfcam-bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
if(TARGET rfcam_drivers_rig)
  target_link_libraries(rfcam-bench PRIVATE rfcam_drivers_rig)
  target_compile_definitions(rfcam-bench PRIVATE RFCAM_BENCH_HAVE_RIG)
endif()
if(TARGET OpenCV::imgproc)
  target_link_libraries(rfcam-bench PRIVATE OpenCV::imgproc)
  target_compile_definitions(rfcam-bench PRIVATE RFCAM_BENCH_HAVE_OPENCV)
endif()
# The report is written with nlohmann-json (header-only, the same on every
# architecture). Its headers alone, through a folder holding only them, so that
# the cross builds (the pipeline-only aarch64 one has no sysroot) see no other
# header of the build machine.
find_path(RFCAM_NLOHMANN_JSON_DIR nlohmann/json.hpp NO_CMAKE_FIND_ROOT_PATH)
if(NOT RFCAM_NLOHMANN_JSON_DIR)
  message(FATAL_ERROR "nlohmann/json.hpp not found: apt-get install nlohmann-json3-dev (scripts/install-deps)")
endif()
file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/json-include)
file(CREATE_LINK ${RFCAM_NLOHMANN_JSON_DIR}/nlohmann ${CMAKE_CURRENT_BINARY_DIR}/json-include/nlohmann SYMBOLIC)
target_include_directories(rfcam-bench SYSTEM PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/json-include)
