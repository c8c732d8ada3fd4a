# SPDX-License-Identifier: MIT
# STM32F405 firmware ELF (cross build, toolchains/arm-none-eabi.cmake) and its size report.
set(RFCAM_MCU_FLASH_BUDGET 32768)
set(RFCAM_MCU_RAM_BUDGET 16384)
set(_mcu ${CMAKE_CURRENT_SOURCE_DIR}/../..)

add_executable(rfcam_mcu_stm32f405
  startup.c board.c main.c
  ${_mcu}/core/rfc_core.c ${_mcu}/core/rfc_pattern.c ${_mcu}/core/rfc_timeline.c
  ${_mcu}/protocol/rfc_frame.c)
set_target_properties(rfcam_mcu_stm32f405 PROPERTIES
  OUTPUT_NAME rfcam-mcu-stm32f405 SUFFIX .elf C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
target_compile_options(rfcam_mcu_stm32f405 PRIVATE -Os -g -Wall -Wextra -Wpedantic -Wshadow
  -Wconversion -Wno-sign-conversion -Werror)
target_compile_definitions(rfcam_mcu_stm32f405 PRIVATE
  RFCAM_MCU_FW_MAJOR=${RFCAM_MCU_FW_MAJOR} RFCAM_MCU_FW_MINOR=${RFCAM_MCU_FW_MINOR}
  RFCAM_MCU_FW_PATCH=${RFCAM_MCU_FW_PATCH})
target_link_options(rfcam_mcu_stm32f405 PRIVATE -T${CMAKE_CURRENT_SOURCE_DIR}/link.ld
  -Wl,-Map=$<TARGET_FILE_DIR:rfcam_mcu_stm32f405>/rfcam-mcu-stm32f405.map)
set_target_properties(rfcam_mcu_stm32f405 PROPERTIES LINK_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/link.ld)

# Runs on every build so the report is always in the log (CI prints it).
add_custom_target(rfcam_mcu_size ALL
  COMMAND ${CMAKE_COMMAND} -DSIZE=${RFCAM_ARM_SIZE} -DELF=$<TARGET_FILE:rfcam_mcu_stm32f405>
          -DFLASH_BUDGET=${RFCAM_MCU_FLASH_BUDGET} -DRAM_BUDGET=${RFCAM_MCU_RAM_BUDGET}
          -P ${_mcu}/cmake/size-report.cmake
  DEPENDS rfcam_mcu_stm32f405 VERBATIM)
if(RFCAM_ARM_OBJCOPY)
  add_custom_command(TARGET rfcam_mcu_stm32f405 POST_BUILD
    COMMAND ${RFCAM_ARM_OBJCOPY} -O binary $<TARGET_FILE:rfcam_mcu_stm32f405>
            $<TARGET_FILE_DIR:rfcam_mcu_stm32f405>/rfcam-mcu-stm32f405.bin VERBATIM)
endif()
