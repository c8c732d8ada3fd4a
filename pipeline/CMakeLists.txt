# SPDX-License-Identifier: MIT
# The pipeline: a pure image-processing library (no I/O, no threads of its own).
add_library(rfcam_pipeline
  src/rig.cpp
  src/hsv.cpp
  src/noise.cpp
  src/average.cpp
  src/colour_matrix.cpp
  src/confidence.cpp
  src/directional.cpp
  src/hysteresis.cpp
  src/extractor.cpp
  src/directions.cpp
  src/fast_extractor.cpp
  src/fast_kernels_scalar.cpp
)
# The fast path's kernels, one translation unit per instruction set. The
# libFuzzer build (parsers, not kernels) has the scalar ones only: under ASan
# and UBSan each vector unit takes clang minutes to compile.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64" AND NOT RFCAM_FUZZ)
  target_sources(rfcam_pipeline PRIVATE src/fast_kernels_avx2.cpp src/fast_kernels_avx512.cpp)
  set_source_files_properties(src/fast_kernels_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
  # GCC 12 warns about its own _mm512_undefined_* in the intrinsic headers.
  set_source_files_properties(src/fast_kernels_avx512.cpp PROPERTIES
    COMPILE_OPTIONS "-mavx512f;-mavx512bw;-mavx512dq;-mavx512vl;-mavx512vbmi;-Wno-maybe-uninitialized;-Wno-uninitialized")
  target_compile_definitions(rfcam_pipeline PRIVATE RFCAM_HAVE_AVX2_KERNELS RFCAM_HAVE_AVX512_KERNELS)
  # The NEON kernels through SIMDe (libsimde-dev), 128-bit SSE4.1 without AVX:
  # `--isa neon-simde`, the board's kernels timed at their own width here.
  find_path(RFCAM_SIMDE_INCLUDE_DIR simde/arm/neon.h)
  if(RFCAM_SIMDE_INCLUDE_DIR)
    target_sources(rfcam_pipeline PRIVATE src/fast_kernels_neon_simde.cpp)
    set_source_files_properties(src/fast_kernels_neon_simde.cpp PROPERTIES
      COMPILE_OPTIONS "-msse4.1;-mno-avx;-mno-avx2;-mno-fma"
      COMPILE_DEFINITIONS "RFCAM_NEON_SIMDE"
      INCLUDE_DIRECTORIES "${RFCAM_SIMDE_INCLUDE_DIR}")
    target_compile_definitions(rfcam_pipeline PRIVATE RFCAM_HAVE_NEON_SIMDE_KERNELS)
  else()
    message(STATUS "SIMDe not found (libsimde-dev): no neon-simde kernels")
  endif()
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "aarch64|arm64")
  target_sources(rfcam_pipeline PRIVATE src/fast_kernels_neon.cpp)
endif()
target_include_directories(rfcam_pipeline PUBLIC include)
# Bit-exact agreement between the reference and the SIMD paths: no contraction into FMA.
target_compile_options(rfcam_pipeline PRIVATE -ffp-contract=off)
find_package(Threads REQUIRED)
target_link_libraries(rfcam_pipeline PUBLIC Threads::Threads PRIVATE rfcam_warnings)

# The Canny baseline wraps OpenCV, so it lives apart from the core library
# (the aarch64 cross build of the core needs no OpenCV).
if(NOT RFCAM_PIPELINE_ONLY)
  add_library(rfcam_pipeline_cv src/canny.cpp)
  target_link_libraries(rfcam_pipeline_cv PUBLIC rfcam_pipeline OpenCV::imgproc PRIVATE rfcam_warnings)
endif()

# Bin picking: part poses from oriented depth edges (pipeline/pose, plain C++).
add_subdirectory(pose)
