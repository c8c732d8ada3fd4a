# SPDX-License-Identifier: MIT
# Prints the firmware's flash and RAM use against its budget; fails the build when over.
# Usage: cmake -DSIZE=arm-none-eabi-size -DELF=fw.elf -DFLASH_BUDGET=32768 -DRAM_BUDGET=16384 -P size-report.cmake
execute_process(COMMAND ${SIZE} --format=berkeley ${ELF} OUTPUT_VARIABLE out RESULT_VARIABLE rc)
if(NOT rc EQUAL 0)
  message(FATAL_ERROR "size-report: ${SIZE} failed on ${ELF}")
endif()
string(REGEX MATCH "\n[ \t]*([0-9]+)[ \t]+([0-9]+)[ \t]+([0-9]+)" _m "${out}")
set(text ${CMAKE_MATCH_1})
set(data ${CMAKE_MATCH_2})
set(bss ${CMAKE_MATCH_3})
math(EXPR flash "${text} + ${data}")
math(EXPR ram "${data} + ${bss}")
math(EXPR flash_pct "100 * ${flash} / ${FLASH_BUDGET}")
math(EXPR ram_pct "100 * ${ram} / ${RAM_BUDGET}")
get_filename_component(name ${ELF} NAME)
message("rfcam-mcu size report (${name}): flash ${flash} / ${FLASH_BUDGET} bytes (${flash_pct}%), "
        "RAM ${ram} / ${RAM_BUDGET} bytes (${ram_pct}%, stack included) [text ${text} data ${data} bss ${bss}]")
if(flash GREATER FLASH_BUDGET OR ram GREATER RAM_BUDGET)
  message(FATAL_ERROR "rfcam-mcu: over budget")
endif()
