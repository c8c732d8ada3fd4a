# SPDX-License-Identifier: MIT
# rfcamd: the appliance daemon (library for tests + executable), and the protocol codec the clients share.
add_library(rfcam_appliance_protocol STATIC protocol.cpp stream_client.cpp)
target_include_directories(rfcam_appliance_protocol PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rfcam_appliance_protocol PUBLIC rfcam_pipeline PRIVATE rfcam_appliance_common rfcam_warnings)
find_package(nlohmann_json 3.11 REQUIRED) # INFO and STATUS (rfcamd), the client's reading of them
target_link_libraries(rfcam_appliance_protocol PRIVATE nlohmann_json::nlohmann_json)

# Bin picking in the appliance (docs/picking.md): part models by name, the detections' JSON
# (rfcam pick's poses.json, rfcamd's POSES).
add_library(rfcam_appliance_picking STATIC picking.cpp)
target_include_directories(rfcam_appliance_picking PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(rfcam_appliance_picking PUBLIC rfcam_pipeline_pose nlohmann_json::nlohmann_json
  PRIVATE rfcam_drivers_io tomlplusplus::tomlplusplus rfcam_warnings)

add_library(rfcam_appliance_daemon STATIC
  log.cpp config.cpp pairing.cpp led_controller.cpp stream_server.cpp daemon_console.cpp daemon.cpp
  http_server.cpp http_page.cpp http_render.cpp http_metrics.cpp pose_worker.cpp)
target_include_directories(rfcam_appliance_daemon PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(rfcam_appliance_daemon PRIVATE RFCAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(rfcam_appliance_daemon PUBLIC rfcam_appliance_protocol rfcam_drivers_camera rfcam_drivers_gpio rfcam_drivers_mculink rfcam_appliance_common rfcam_pipeline
  rfcam_appliance_console rfcam_appliance_calibration rfcam_appliance_picking tomlplusplus::tomlplusplus PRIVATE rfcam_warnings)
# The HTTP live view (docs/http.md): libmicrohttpd (libmicrohttpd-dev) and libjpeg (libjpeg62-turbo-dev).
find_package(PkgConfig REQUIRED)
pkg_check_modules(LIBMICROHTTPD REQUIRED IMPORTED_TARGET libmicrohttpd)
find_package(JPEG REQUIRED)
target_link_libraries(rfcam_appliance_daemon PRIVATE PkgConfig::LIBMICROHTTPD JPEG::JPEG nlohmann_json::nlohmann_json)

add_executable(rfcamd main.cpp)
target_compile_definitions(rfcamd PRIVATE RFCAM_VERSION="${PROJECT_VERSION}")
target_link_libraries(rfcamd PRIVATE rfcam_appliance_daemon rfcam_warnings)
find_package(PkgConfig)
if(PkgConfig_FOUND)
  pkg_check_modules(LIBSYSTEMD IMPORTED_TARGET libsystemd)
endif()
if(LIBSYSTEMD_FOUND)
  target_link_libraries(rfcamd PRIVATE PkgConfig::LIBSYSTEMD)
  target_compile_definitions(rfcamd PRIVATE RFCAM_HAVE_SYSTEMD=1)
endif()

# The rfcam tool's client commands (get, stream, status) speak the same protocol.
target_link_libraries(rfcam PRIVATE rfcam_appliance_protocol rfcam_appliance_picking) # and `rfcam pick`

# Boot-and-run: binary, unit, sysusers/tmpfiles, udev rules, default configuration.
include(GNUInstallDirs)
install(TARGETS rfcamd rfcam RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(RFCAM_SYSTEMD_UNIT_DIR "lib/systemd/system" CACHE STRING "Where the systemd unit goes (relative to the prefix)")
# The unit in systemd/ names /usr/bin and /etc (a distribution's layout); the installed
# copy names this install's directories.
file(READ ${PROJECT_SOURCE_DIR}/systemd/rfcamd.service _unit)
string(REPLACE "/usr/bin/" "${CMAKE_INSTALL_FULL_BINDIR}/" _unit "${_unit}")
string(REPLACE "/etc/rfcam/" "${CMAKE_INSTALL_FULL_SYSCONFDIR}/rfcam/" _unit "${_unit}")
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/rfcamd.service "${_unit}")
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/systemd/rfcamd.service)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/rfcamd.service DESTINATION ${RFCAM_SYSTEMD_UNIT_DIR})
set(RFCAM_UDEV_RULES_DIR "lib/udev/rules.d" CACHE STRING "Where the udev rules go (relative to the prefix)")
install(FILES ${PROJECT_SOURCE_DIR}/systemd/rfcamd.sysusers DESTINATION lib/sysusers.d RENAME rfcamd.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/rfcamd.tmpfiles DESTINATION lib/tmpfiles.d RENAME rfcamd.conf)
install(FILES ${PROJECT_SOURCE_DIR}/systemd/99-rfcamd.rules DESTINATION ${RFCAM_UDEV_RULES_DIR})
install(FILES ${PROJECT_SOURCE_DIR}/config/rfcamd.toml ${PROJECT_SOURCE_DIR}/config/rig-8.toml
  DESTINATION ${CMAKE_INSTALL_SYSCONFDIR}/rfcam)
# Examples beside the defaults: the virtual-rig configuration (rfcamd with no
# hardware) and a calibration file; man pages; the documentation.
install(FILES ${PROJECT_SOURCE_DIR}/config/sim.toml ${PROJECT_SOURCE_DIR}/config/rig-8.toml
              ${PROJECT_SOURCE_DIR}/config/calibration-sample.toml
  DESTINATION ${CMAKE_INSTALL_DATADIR}/rfcam/examples)
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/rfcam.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${PROJECT_SOURCE_DIR}/docs/man/rfcamd.8 DESTINATION ${CMAKE_INSTALL_MANDIR}/man8)
file(GLOB _rfcam_docs ${PROJECT_SOURCE_DIR}/docs/*.md)
install(FILES ${PROJECT_SOURCE_DIR}/README.md ${_rfcam_docs} DESTINATION ${CMAKE_INSTALL_DOCDIR})
