# SPDX-License-Identifier: MIT
# The live view in a real browser: headless chromium (Debian's) driven by playwright-core (npm, cached
# outside the tree by setup-node.sh). Skipped (exit 77) when chromium or node is missing.
if(CMAKE_CROSSCOMPILING)
  return() # the browser runs on the build machine: the host build has this test
endif()
add_test(NAME "browser: live view draws >= 10 frames with the edges in LED hues - /metrics parses"
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/run.sh $<TARGET_FILE:rfcamd> ${PROJECT_SOURCE_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/out)
set_tests_properties("browser: live view draws >= 10 frames with the edges in LED hues - /metrics parses" PROPERTIES
  SKIP_RETURN_CODE 77 TIMEOUT 120 LABELS browser)
