# SPDX-License-Identifier: MIT
# doctest suites, one executable per area, registered with CTest.
function(rfcam_add_test_suite name)
  # CTest takes a test's name as a list: a ';' in a TEST_CASE name splits it into names that
  # match no test case, so doctest runs none and CTest reports a pass. Refuse such names.
  foreach(src ${ARGN})
    if(NOT IS_ABSOLUTE ${src})
      set(src ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    endif()
    file(STRINGS ${src} bad REGEX "TEST_CASE\\(\"[^\"]*[;]")
    if(bad)
      message(FATAL_ERROR "${src}: a TEST_CASE name holds ';', which CTest would split into names that run nothing")
    endif()
  endforeach()
  add_executable(${name} ${CMAKE_SOURCE_DIR}/tests/doctest_main.cpp ${ARGN})
  # The tests read JPEG and BMP as the rfcam tool does (image_io_cv).
  target_link_libraries(${name} PRIVATE doctest::doctest rfcam_drivers_io_cv rfcam_warnings)
  doctest_discover_tests(${name})
endfunction()

# Tests that run the built tools as child processes run them through the
# cross build's emulator (qemu-aarch64 -L SYSROOT), as CTest runs the suites.
set(RFCAM_TEST_EXEC_PREFIX "")
if(CMAKE_CROSSCOMPILING_EMULATOR)
  list(JOIN CMAKE_CROSSCOMPILING_EMULATOR " " _rfcam_emulator)
  set(RFCAM_TEST_EXEC_PREFIX "${_rfcam_emulator} ")
endif()

foreach(area pipeline appliance rig mcu daemon calibration console fuzz board pose browser)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    if(RFCAM_PIPELINE_ONLY AND NOT area STREQUAL "pipeline")
      continue()
    endif()
    add_subdirectory(${area})
  endif()
endforeach()
