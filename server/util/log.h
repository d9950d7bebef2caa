#pragma once
// The process's one logger: leveled lines to stderr, safe to call from any thread.

#include <fmt/format.h>
#include <string_view>

namespace frameless::log {

enum class Level { debug, info, warning, error };

void set_level(Level level);
Level level();
void write(Level level, std::string_view message);

template <typename... Args>
void info(fmt::format_string<Args...> fmt, Args&&... args) {
  if (level() <= Level::info) write(Level::info, fmt::format(fmt, std::forward<Args>(args)...));
}
template <typename... Args>
void warning(fmt::format_string<Args...> fmt, Args&&... args) {
  if (level() <= Level::warning) write(Level::warning, fmt::format(fmt, std::forward<Args>(args)...));
}
template <typename... Args>
void error(fmt::format_string<Args...> fmt, Args&&... args) {
  write(Level::error, fmt::format(fmt, std::forward<Args>(args)...));
}
template <typename... Args>
void debug(fmt::format_string<Args...> fmt, Args&&... args) {
  if (level() <= Level::debug) write(Level::debug, fmt::format(fmt, std::forward<Args>(args)...));
}

}  // namespace frameless::log
