#include "shading/perlin_noise.h"

#include <cmath>
#include <utility>

#include "util/splitmix64.h"

namespace frameless::shading {
namespace {

float fade(float t) { return t * t * t * (t * (t * 6.0f - 15.0f) + 10.0f); }
float lerp(float t, float a, float b) { return a + t * (b - a); }

// The dot product of (x, y, z) with one of the 12 cube-edge gradients the hash picks.
float gradient(int hash, float x, float y, float z) {
  int h = hash & 15;
  float u = h < 8 ? x : y;
  float v = h < 4 ? y : (h == 12 || h == 14 ? x : z);
  return ((h & 1) ? -u : u) + ((h & 2) ? -v : v);
}

}  // namespace

PerlinNoise::PerlinNoise(uint64_t seed) {
  std::array<uint8_t, 256> p;
  for (int i = 0; i < 256; ++i) p[size_t(i)] = uint8_t(i);
  // Fisher-Yates with SplitMix64 draws.
  SplitMix64 random(seed);
  for (int i = 255; i > 0; --i) std::swap(p[size_t(i)], p[size_t(random.next() % uint64_t(i + 1))]);
  for (int i = 0; i < 512; ++i) permutation_[size_t(i)] = p[size_t(i & 255)];
}

float PerlinNoise::noise(glm::vec3 point) const {
  const float fx = std::floor(point.x), fy = std::floor(point.y), fz = std::floor(point.z);
  const int X = int(int64_t(fx) & 255), Y = int(int64_t(fy) & 255), Z = int(int64_t(fz) & 255);
  const float x = point.x - fx, y = point.y - fy, z = point.z - fz;
  const float u = fade(x), v = fade(y), w = fade(z);
  const auto& P = permutation_;
  auto at = [&](int i) { return int(P[size_t(i)]); };
  int A = at(X) + Y, AA = at(A) + Z, AB = at(A + 1) + Z;
  int B = at(X + 1) + Y, BA = at(B) + Z, BB = at(B + 1) + Z;
  return lerp(w,
              lerp(v, lerp(u, gradient(at(AA), x, y, z), gradient(at(BA), x - 1, y, z)),
                   lerp(u, gradient(at(AB), x, y - 1, z), gradient(at(BB), x - 1, y - 1, z))),
              lerp(v, lerp(u, gradient(at(AA + 1), x, y, z - 1), gradient(at(BA + 1), x - 1, y, z - 1)),
                   lerp(u, gradient(at(AB + 1), x, y - 1, z - 1), gradient(at(BB + 1), x - 1, y - 1, z - 1))));
}

float PerlinNoise::turbulence(glm::vec3 p, int octaves) const {
  float sum = 0.0f, scale = 1.0f;
  for (int i = 0; i < octaves; ++i) {
    sum += std::abs(noise(p * scale)) / scale;
    scale *= 2.0f;
  }
  return sum;
}

}  // namespace frameless::shading
