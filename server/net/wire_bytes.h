#pragma once
// Little-endian values in and out of the protocol's binary messages. The protocol is
// little-endian, as is every machine we build for; these keep it explicit.

#include <bit>
#include <cstdint>
#include <cstring>
#include <vector>

namespace frameless::net {

static_assert(std::endian::native == std::endian::little, "deltas are encoded little-endian");

template <typename T>
void put_le(std::vector<uint8_t>& out, T value) {
  const auto* bytes = reinterpret_cast<const uint8_t*>(&value);
  out.insert(out.end(), bytes, bytes + sizeof(T));
}

template <typename T>
T get_le(const uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof(T));
  return v;
}

}  // namespace frameless::net
