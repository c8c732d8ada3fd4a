# SPDX-License-Identifier: MIT
# rfcam: depth-edge camera appliance (Rainbow Flash Camera). Top-level build.
cmake_minimum_required(VERSION 3.25)
project(rfcam VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
list(APPEND CMAKE_MODULE_PATH ${CMAKE_CURRENT_SOURCE_DIR}/cmake)

option(RFCAM_WERROR "Treat warnings as errors" OFF)
option(RFCAM_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(RFCAM_BUILD_TESTS "Build the doctest suites" ON)
option(RFCAM_BUILD_BENCH "Build the benchmarks (bench/; not installed)" ON)
# The pipeline alone (no OpenCV, no TOML, no appliance): what the aarch64
# cross build and the fast-path benchmarks need.
option(RFCAM_PIPELINE_ONLY "Build only the pipeline library and its tests" OFF)

# No contraction of a * b + c into a fused multiply-add anywhere: aarch64 (and
# x86 with AVX-512 or FMA) would otherwise round differently from x86-64's
# default build, and the virtual rig's scenes, the eval figures and the
# pipeline's exactness must be the same on the board as here.
add_compile_options(-ffp-contract=off)

add_library(rfcam_warnings INTERFACE)
target_compile_options(rfcam_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
  -Wno-sign-conversion $<$<BOOL:${RFCAM_WERROR}>:-Werror>)
if(RFCAM_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all)
  add_link_options(-fsanitize=address,undefined)
endif()
# libFuzzer targets (tests/fuzz/, clang only): every library instrumented for
# coverage and the sanitizers; the targets link libFuzzer's main.
option(RFCAM_FUZZ "Build the libFuzzer targets (clang)" OFF)
if(RFCAM_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "RFCAM_FUZZ needs clang (the fuzz preset sets it)")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=all -g)
  add_link_options(-fsanitize=address,undefined)
endif()

if(RFCAM_BUILD_TESTS)
  enable_testing()
  find_package(doctest REQUIRED)
  include(doctest)
endif()

if(NOT RFCAM_PIPELINE_ONLY)
  find_package(OpenCVSlim REQUIRED)
  find_package(tomlplusplus REQUIRED)
  find_package(CLI11 REQUIRED)
endif()

add_subdirectory(pipeline)
# The MCU firmware's portable core (host build, for tests and the virtual rig)
# and, when an arm-none-eabi toolchain is present, the firmware itself.
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/mcu/CMakeLists.txt AND NOT RFCAM_PIPELINE_ONLY)
  add_subdirectory(mcu)
endif()
if(NOT RFCAM_PIPELINE_ONLY)
  add_subdirectory(drivers)
  add_subdirectory(appliance)
endif()
if(RFCAM_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(RFCAM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
