# SPDX-License-Identifier: MIT
# doctest suites, one executable per area, registered with CTest.

# doctest's main() compiled once for every suite (its implementation is
# several seconds of compile per object).
add_library(rfcam_doctest_main OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/doctest_main.cpp)
target_link_libraries(rfcam_doctest_main PRIVATE doctest::doctest rfcam_warnings)

# rfcam_add_test_suite(NAME [IMAGE_CODECS] [COST N] SOURCES...): IMAGE_CODECS links
# JPEG and BMP reading through OpenCV imgcodecs (image_io_cv), as the rfcam tool
# has it; without it a suite loads no OpenCV codec libraries (~150 shared
# libraries: under qemu-aarch64 each test's start is then 0.05 s instead of 0.6 s).
# COST: CTest starts the suite's tests before those of lower cost (default 0),
# for a suite that holds a long test, so that it does not run last on a fresh
# tree (CTest has no timings of its own there).
function(rfcam_add_test_suite name)
  cmake_parse_arguments(PARSE_ARGV 1 arg "IMAGE_CODECS" "COST" "")
  set(srcs ${arg_UNPARSED_ARGUMENTS})
  # CTest takes a test's name as a list: a ';' in a TEST_CASE name splits it into names that
  # match no test case, so doctest runs none and CTest reports a pass. Refuse such names.
  foreach(src ${srcs})
    if(NOT IS_ABSOLUTE ${src})
      set(src ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    endif()
    file(STRINGS ${src} bad REGEX "TEST_CASE\\(\"[^\"]*[;]")
    if(bad)
      message(FATAL_ERROR "${src}: a TEST_CASE name holds ';', which CTest would split into names that run nothing")
    endif()
  endforeach()
  add_executable(${name} ${srcs})
  target_link_libraries(${name} PRIVATE rfcam_doctest_main doctest::doctest rfcam_warnings)
  if(arg_IMAGE_CODECS)
    target_link_libraries(${name} PRIVATE rfcam_drivers_io_cv)
  endif()
  set(props)
  if(arg_COST)
    set(props PROPERTIES COST ${arg_COST})
  endif()
  doctest_discover_tests(${name} ${props})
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
