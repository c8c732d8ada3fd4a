# SPDX-License-Identifier: MIT
# File formats the drivers and the appliance share: PNG/image I/O with size
# limits, the rig file (rig.toml) and TOML value helpers. Below both layers,
# so that no driver includes a folder of the appliance.
add_library(rfcam_drivers_io STATIC
  image_io.cpp
  rig_file.cpp
  toml_text.cpp
)
target_include_directories(rfcam_drivers_io PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
find_package(PNG REQUIRED)
target_link_libraries(rfcam_drivers_io PUBLIC rfcam_pipeline tomlplusplus::tomlplusplus
  PRIVATE PNG::PNG rfcam_warnings)

# JPEG and BMP reading through OpenCV imgcodecs (image_io_cv.hpp). An OBJECT
# library, so that linking it always brings its registration with image_io;
# the command-line tool and the tests link it, the daemon does not (image_io.hpp says why).
add_library(rfcam_drivers_io_cv OBJECT image_io_cv.cpp)
target_include_directories(rfcam_drivers_io_cv PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rfcam_drivers_io_cv PUBLIC rfcam_drivers_io OpenCV::imgcodecs PRIVATE OpenCV::imgproc rfcam_warnings)
