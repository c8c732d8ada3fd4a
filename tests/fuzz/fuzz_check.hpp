// SPDX-License-Identifier: MIT
// A property check for fuzz targets: a failed one aborts with what failed,
// so libFuzzer keeps the input as a crasher and the plain driver's test fails.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#define FUZZ_CHECK(cond)                                                                         \
    do {                                                                                         \
        if (!(cond)) {                                                                           \
            std::fprintf(stderr, "%s:%d: property failed: %s\n", __FILE__, __LINE__, #cond);   \
            std::abort();                                                                        \
        }                                                                                        \
    } while (0)

/// An error message as every reader promises it: not empty, printable ASCII, no line end.
inline bool one_printable_line(const std::string& s) {
    for (unsigned char c : s)
        if (c < 0x20 || c >= 0x7f) return false;
    return !s.empty();
}

/// A file reader's error: one printable line starting with "SOURCE: " (printed when it is not).
#define FUZZ_CHECK_ERROR_LINE(err, source)                                                       \
    do {                                                                                         \
        if (!one_printable_line(err)) std::fprintf(stderr, "error: %s\n", (err).c_str());       \
        FUZZ_CHECK((err).rfind(std::string(source) + ": ", 0) == 0);                             \
        FUZZ_CHECK(one_printable_line(err));                                                     \
    } while (0)
