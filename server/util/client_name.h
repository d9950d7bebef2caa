#pragma once
// The names clients use for things on the server (sessions, scenes): 1 to 64 of A-Za-z0-9_.-.
// Never a path, never anything a log line or a URL would need to escape.

#include <cctype>
#include <string_view>

namespace frameless {

inline bool valid_client_name(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  for (char c : name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-')) return false;
  return true;
}

}  // namespace frameless
