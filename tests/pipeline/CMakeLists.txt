# SPDX-License-Identifier: MIT
rfcam_add_test_suite(rfcam_pipeline_tests
  test_rig.cpp
  test_hsv.cpp
  test_directional.cpp
  test_hysteresis.cpp
  test_extractors.cpp
  test_fast.cpp
  test_noise.cpp
  test_average.cpp
  test_colour_matrix.cpp
)
target_link_libraries(rfcam_pipeline_tests PRIVATE rfcam_pipeline)
if(NOT RFCAM_PIPELINE_ONLY)
  # Checks against OpenCV itself (host build only).
  rfcam_add_test_suite(rfcam_pipeline_cv_tests IMAGE_CODECS test_hsv_opencv.cpp test_canny.cpp)
  target_link_libraries(rfcam_pipeline_cv_tests PRIVATE rfcam_pipeline_cv)
endif()
