#include "scene/scene_budget.h"

#include <fmt/format.h>

namespace frameless {

void SceneBudget::charge(uint64_t count, size_t bytes_each, const InputLocation& where, const std::string& what) {
  const size_t left = limit_ - used_;
  if (bytes_each != 0 && count > left / bytes_each)
    throw UserError(where, fmt::format("{} ({} x {} bytes) exceed the scene budget of {} MiB ({} MiB used so far)",
                                       what, count, bytes_each, limit_ >> 20, used_ >> 20));
  used_ += size_t(count) * bytes_each;
}

}  // namespace frameless
