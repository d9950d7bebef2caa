#pragma once
// CHECK for programmer errors: invariants the code itself must keep. Failing one is a bug, so it
// aborts with the condition and location instead of producing a wrong image.

#include <cstdio>
#include <cstdlib>

#define FRAMELESS_CHECK(cond)                                                                    \
  do {                                                                                           \
    if (!(cond)) {                                                                               \
      std::fprintf(stderr, "frameless: CHECK failed at %s:%d: %s\n", __FILE__, __LINE__, #cond); \
      std::abort();                                                                              \
    }                                                                                            \
  } while (0)
