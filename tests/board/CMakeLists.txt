# SPDX-License-Identifier: MIT
# Tests of the board's own build (the arm64 cross build with its sysroot):
# the arm64 rfcamd end to end under qemu-aarch64 against the host build.
if(CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64" AND RFCAM_ARM64_SYSROOT)
  set(RFCAM_HOST_BUILD_DIR "${CMAKE_SOURCE_DIR}/build/release" CACHE PATH
      "Host build whose rfcam and rfcamd the arm64 end-to-end test runs against")
  add_test(NAME board.arm64_e2e
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/arm64_e2e_test.sh $<TARGET_FILE:rfcamd>
                   ${RFCAM_HOST_BUILD_DIR} ${RFCAM_ARM64_SYSROOT} ${CMAKE_SOURCE_DIR})
  set_tests_properties(board.arm64_e2e PROPERTIES TIMEOUT 300 PASS_REGULAR_EXPRESSION "1 passed, 0 failed")
endif()

# The source tree's layering (pipeline < drivers < appliance), checked on every build.
add_test(NAME board.layering COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/layering_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(board.layering PROPERTIES TIMEOUT 60)
