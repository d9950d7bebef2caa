#include "scene/scene_budget.h"

#include <fmt/format.h>

#include <atomic>

namespace frameless {
namespace {

std::atomic<size_t> default_limit_bytes{SceneBudget::kDefaultLimitBytes};

}  // namespace

void SceneBudget::set_default_limit(size_t bytes) { default_limit_bytes.store(bytes); }
size_t SceneBudget::default_limit() { return default_limit_bytes.load(); }

void SceneBudget::charge(uint64_t count, size_t bytes_each, const InputLocation& where, const std::string& what) {
  const size_t left = limit_ - used_;
  if (bytes_each != 0 && count > left / bytes_each)
    throw UserError(where, fmt::format("{} ({} x {} bytes) exceed the scene budget of {} MiB ({} MiB used so far)",
                                       what, count, bytes_each, limit_ >> 20, used_ >> 20));
  used_ += size_t(count) * bytes_each;
}

}  // namespace frameless
