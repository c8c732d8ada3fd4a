# SPDX-License-Identifier: MIT
# Drivers: hardware behind small interfaces, each with a simulated twin.
foreach(part io rig mculink camera gpio)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt)
    add_subdirectory(${part})
  endif()
endforeach()
