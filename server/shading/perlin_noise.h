#pragma once
// Ken Perlin's improved noise (2002): gradient noise on the integer lattice, zero at lattice
// points, continuous with continuous derivatives, in about [-1, 1]. The permutation comes from
// a seed through our own shuffle, so a seed gives the same noise on every machine (std::shuffle
// may differ between standard libraries).

#include <array>
#include <cstdint>
#include <glm/vec3.hpp>

namespace frameless::shading {

class PerlinNoise {
 public:
  explicit PerlinNoise(uint64_t seed = 0);

  float noise(glm::vec3 p) const;
  // Sum of |noise| over octaves, each at twice the frequency and half the amplitude: the
  // "turbulence" of Perlin's marble.
  float turbulence(glm::vec3 p, int octaves) const;

 private:
  std::array<uint8_t, 512> permutation_;
};

}  // namespace frameless::shading
