#pragma once
// What one sample carries through the tracer besides its rays: the counts of rays it traced,
// the scene time it sees (where dynamic objects are) and its own random stream (stochastic soft
// shadows). Each render thread owns its contexts, so nothing here is shared.

#include <cstdint>

namespace frameless {

struct RayCounts {
  uint64_t primary = 0;
  uint64_t shadow = 0;
  uint64_t secondary = 0;
  uint64_t total() const { return primary + shadow + secondary; }
  RayCounts& operator+=(const RayCounts& o) {
    primary += o.primary;
    shadow += o.shadow;
    secondary += o.secondary;
    return *this;
  }
};

// SplitMix64 (Steele et al. 2014): tiny state, and any seed gives a good stream, so a sample can
// be seeded from its pixel and visit and images stay reproducible.
class SampleRandom {
 public:
  explicit SampleRandom(uint64_t seed = 0) : state_(seed) {}
  void seed(uint64_t a, uint64_t b = 0) { state_ = a * 0x9e3779b97f4a7c15ull ^ (b + 0x632be59bd9b4e019ull); }
  uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, 1).
  float uniform() { return float(next() >> 40) * (1.0f / 16777216.0f); }

 private:
  uint64_t state_;
};

struct SampleContext {
  RayCounts counts;
  float time = 0.0f;  // scene seconds
  SampleRandom random;
};

}  // namespace frameless
