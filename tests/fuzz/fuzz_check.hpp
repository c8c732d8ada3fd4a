// SPDX-License-Identifier: MIT
// A property check for fuzz targets: a failed one aborts with what failed,
// so libFuzzer keeps the input as a crasher and the plain driver's test fails.
#pragma once

#include <cstdio>
#include <cstdlib>

#define FUZZ_CHECK(cond)                                                                         \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            std::fprintf(stderr, "%s:%d: property failed: %s\n", __FILE__, __LINE__, #cond);   \
            std::abort();                                                                        \
        }                                                                                        \
    } while (0)
