#pragma once
// SplitMix64 (Steele, Lea and Flood 2014): a tiny random generator that any seed starts well and
// that gives the same numbers on every platform and standard library (std distributions and
// std::shuffle do not), for everything that must be reproducible from a seed: sphere sets, chunk
// permutations, noise permutations, stochastic samples.

#include <cstdint>

namespace frameless {

class SplitMix64 {
 public:
  explicit SplitMix64(uint64_t seed = 0) : state_(seed) {}

  uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1), 24 bits.
  float uniform() { return float(next() >> 40) * (1.0f / 16777216.0f); }
  // A fresh stream from two numbers (a pixel and a visit, say).
  void reseed(uint64_t a, uint64_t b = 0) { state_ = a * 0x9e3779b97f4a7c15ull ^ (b + 0x632be59bd9b4e019ull); }

 private:
  uint64_t state_;
};

}  // namespace frameless
