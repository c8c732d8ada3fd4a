# SPDX-License-Identifier: MIT
# Camera backends behind one interface: libcamera (real sensor), virtual rig (live renderer + simulated MCU), replay.
add_library(rfcam_drivers_camera STATIC
  src/frame_format.cpp
  src/sim_mcu_port.cpp
  src/virtual_rig_camera.cpp
  src/replay_camera.cpp
)
target_include_directories(rfcam_drivers_camera PUBLIC include)
find_package(Threads REQUIRED)
target_link_libraries(rfcam_drivers_camera PUBLIC rfcam_pipeline rfcam_drivers_rig rfcam_drivers_mculink Threads::Threads
  PRIVATE rfcam_drivers_io tomlplusplus::tomlplusplus rfcam_warnings)

# The libcamera backend only where libcamera is installed (Debian 12: libcamera-dev 0.0.3).
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBCAMERA IMPORTED_TARGET libcamera)
endif()
if(LIBCAMERA_FOUND)
  target_sources(rfcam_drivers_camera PRIVATE src/libcamera_camera.cpp)
  target_link_libraries(rfcam_drivers_camera PUBLIC PkgConfig::LIBCAMERA)
  target_compile_definitions(rfcam_drivers_camera PUBLIC RFCAM_HAVE_LIBCAMERA=1)
  message(STATUS "rfcam camera: libcamera ${LIBCAMERA_VERSION} backend enabled")
else()
  message(STATUS "rfcam camera: libcamera not found, backend disabled (scripts/install-deps installs libcamera-dev)")
endif()
