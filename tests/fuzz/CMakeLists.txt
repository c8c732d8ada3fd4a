# SPDX-License-Identifier: MIT
# One fuzz target per parser. Every build: the plain driver runs the target's
# seed corpus and kept crashers (corpus/<name>/) as a CTest case. With
# RFCAM_FUZZ (the fuzz preset, clang): fuzz-<name>, the libFuzzer binary.
function(rfcam_add_fuzz_target name)
  set(src ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${name}.cpp)
  add_executable(fuzz-${name}-corpus ${CMAKE_CURRENT_SOURCE_DIR}/driver_main.cpp ${src})
  target_link_libraries(fuzz-${name}-corpus PRIVATE ${ARGN} rfcam_warnings)
  add_test(NAME fuzz.${name}.corpus
           COMMAND fuzz-${name}-corpus ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${name})
  if(RFCAM_FUZZ)
    add_executable(fuzz-${name} ${src})
    target_link_libraries(fuzz-${name} PRIVATE ${ARGN})
    target_link_options(fuzz-${name} PRIVATE -fsanitize=fuzzer)
  endif()
endfunction()

rfcam_add_fuzz_target(mcu_framing rfcam_mcu_protocol)
rfcam_add_fuzz_target(mcu_core rfcam_mcu_core_host)
rfcam_add_fuzz_target(mcu_link rfcam_drivers_mculink)
rfcam_add_fuzz_target(rig_file rfcam_drivers_io)
rfcam_add_fuzz_target(scene_toml rfcam_drivers_rig)
rfcam_add_fuzz_target(console_line rfcam_appliance_console)
rfcam_add_fuzz_target(console_session rfcam_appliance_console)
rfcam_add_fuzz_target(edge_frame rfcam_appliance_protocol rfcam_drivers_io)
rfcam_add_fuzz_target(daemon_config rfcam_appliance_daemon)
rfcam_add_fuzz_target(calibration rfcam_appliance_calibration)
rfcam_add_fuzz_target(replay_manifest rfcam_drivers_camera)
rfcam_add_fuzz_target(image rfcam_drivers_io rfcam_drivers_io_cv OpenCV::imgcodecs OpenCV::imgproc)
rfcam_add_fuzz_target(stream_server rfcam_appliance_daemon)
rfcam_add_fuzz_target(part_model rfcam_appliance_picking)
