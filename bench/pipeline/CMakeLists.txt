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
