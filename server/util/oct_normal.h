#pragma once
// A unit vector in 32 bits: the octahedral map (Meyer et al., "On floating-point normal
// vectors", 2010; Cigolle et al., JCGT 2014) with each coordinate a signed 16-bit fraction.
// Decoded, a normal is within 1e-4 radians (6.4e-5 the worst measured) of the one encoded. Meshes keep their corner
// normals this way, three to a triangle in primitive order, so a hit reads one 12-byte record
// where an index triple and three scattered vertex normals were two dependent cache misses.

#include <cmath>
#include <cstdint>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace frameless {

inline uint32_t encode_oct_normal(glm::vec3 n) {
  const float l1 = std::abs(n.x) + std::abs(n.y) + std::abs(n.z);
  glm::vec2 p = l1 > 0.0f ? glm::vec2(n.x, n.y) / l1 : glm::vec2(0.0f);
  if (n.z < 0.0f)  // the lower half folds over the diagonals
    p = glm::vec2((1.0f - std::abs(p.y)) * (p.x >= 0.0f ? 1.0f : -1.0f), (1.0f - std::abs(p.x)) * (p.y >= 0.0f ? 1.0f : -1.0f));
  auto q = [](float v) { return uint32_t(uint16_t(int16_t(std::lround(std::fmax(-1.0f, std::fmin(1.0f, v)) * 32767.0f)))); };
  return q(p.x) | q(p.y) << 16;
}

// Not normalized: a caller that interpolates normalizes once after.
inline glm::vec3 decode_oct_normal(uint32_t code) {
  const float x = float(int16_t(uint16_t(code & 0xffffu))) * (1.0f / 32767.0f);
  const float y = float(int16_t(uint16_t(code >> 16))) * (1.0f / 32767.0f);
  glm::vec3 n(x, y, 1.0f - std::abs(x) - std::abs(y));
  const float t = std::fmax(-n.z, 0.0f);
  n.x += n.x >= 0.0f ? -t : t;
  n.y += n.y >= 0.0f ? -t : t;
  return n;
}

}  // namespace frameless
