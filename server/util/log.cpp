#include "util/log.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace frameless::log {
namespace {
std::atomic<Level> current_level{Level::info};
std::mutex write_mutex;

const char* name(Level level) {
  switch (level) {
    case Level::debug: return "debug";
    case Level::info: return "info";
    case Level::warning: return "warning";
    case Level::error: return "error";
  }
  return "?";
}
}  // namespace

void set_level(Level level) { current_level.store(level, std::memory_order_relaxed); }
Level level() { return current_level.load(std::memory_order_relaxed); }

void write(Level level, std::string_view message) {
  std::lock_guard lock(write_mutex);
  std::fprintf(stderr, "frameless %s: %.*s\n", name(level), static_cast<int>(message.size()),
               message.data());
}

}  // namespace frameless::log
