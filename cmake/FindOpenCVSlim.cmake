# SPDX-License-Identifier: MIT
# Finds the three OpenCV 4 components rfcam uses (core, imgproc, imgcodecs)
# from Debian's slim -dev packages, which ship no OpenCVConfig.cmake.
# Defines imported targets OpenCV::core, OpenCV::imgproc, OpenCV::imgcodecs.
find_path(OpenCVSlim_INCLUDE_DIR opencv2/core.hpp PATH_SUFFIXES opencv4)
set(_ocv_vars OpenCVSlim_INCLUDE_DIR)
foreach(_c core imgproc imgcodecs)
  find_library(OpenCVSlim_${_c}_LIBRARY opencv_${_c})
  list(APPEND _ocv_vars OpenCVSlim_${_c}_LIBRARY)
endforeach()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(OpenCVSlim REQUIRED_VARS ${_ocv_vars})
if(OpenCVSlim_FOUND)
  foreach(_c core imgproc imgcodecs)
    if(NOT TARGET OpenCV::${_c})
      add_library(OpenCV::${_c} UNKNOWN IMPORTED)
      set_target_properties(OpenCV::${_c} PROPERTIES
        IMPORTED_LOCATION "${OpenCVSlim_${_c}_LIBRARY}"
        INTERFACE_INCLUDE_DIRECTORIES "${OpenCVSlim_INCLUDE_DIR}")
    endif()
  endforeach()
  set_property(TARGET OpenCV::imgproc APPEND PROPERTY INTERFACE_LINK_LIBRARIES OpenCV::core)
  set_property(TARGET OpenCV::imgcodecs APPEND PROPERTY INTERFACE_LINK_LIBRARIES OpenCV::imgproc)
endif()
