// CHECK macros for programming errors (bugs), never for bad user input.
// Bad start-up input throws egoexo::InputError (error.h); expected runtime failures are values.
#pragma once

#include <cstdio>
#include <cstdlib>

#define EGOEXO_CHECK(cond)                                                          \
  do {                                                                              \
    if (!(cond)) {                                                                  \
      std::fprintf(stderr, "%s:%d: CHECK failed: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                 \
    }                                                                               \
  } while (0)
