#pragma once
// Runs a parser that we do not trust to survive hostile input (Assimp: some of its readers
// abort on an assertion or loop forever on a malformed file) in a child process, so a crash or
// a hang there is a one-line error here, never the server's end. The child has a time limit,
// and an address-space limit where the build has no sanitizer (they reserve vast shadow maps).
//
// `work` runs in the child and returns bytes (or throws UserError, whose message comes back);
// its result travels back over a pipe.

#include <chrono>
#include <cstddef>
#include <functional>
#include <string>

#include "util/user_error.h"

namespace frameless {

struct IsolationLimits {
  std::chrono::milliseconds time{60'000};
  size_t address_space_bytes = size_t(16) << 30;
  size_t result_bytes = size_t(4) << 30;
};

// The bytes `work` returned. Throws UserError at `where`: the work's own UserError problem, or
// "... crashed (signal N)", "... took longer than S s", "... ran out of memory".
std::string call_isolated(const std::function<std::string()>& work, const InputLocation& where,
                          const std::string& what, const IsolationLimits& limits = {});

}  // namespace frameless
