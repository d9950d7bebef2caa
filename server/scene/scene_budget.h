#pragma once
// What one scene may take, counted before anything big is allocated: every source of
// primitives (files, generators, tessellation, textures) charges its estimated bytes first, so
// a scene file cannot make the loader allocate past the budget, whatever it asks for.

#include <cstddef>
#include <cstdint>
#include <string>

#include "util/user_error.h"

namespace frameless {

class SceneBudget {
 public:
  // Estimated bytes per primitive once built, Embree's BVH included (measured: a 35-million
  // sphere set took 51 bytes a sphere; a 67-million triangle tessellation about 200 a triangle).
  static constexpr size_t kBytesPerSphere = 64;
  static constexpr size_t kBytesPerTriangle = 200;
  static constexpr size_t kBytesPerTexel = 28;  // float RGB kept, float RGBA while decoding
  static constexpr size_t kBytesPerSplineLeaf = 320;  // a bicubic sub-patch and its box
  static constexpr size_t kBytesPerVoxel = 5;  // a float sample and its share of the macrocells
  // The approximate soft shadows' BVHs, per soft light and occluder (measured, max RSS beside the
  // same scene with hard shadows: 2 million spheres 467-505 bytes a sphere and light, up to 11
  // levels of boxes; a 768k-triangle knot 223 bytes a triangle for its first light, 22 more a light).
  static constexpr size_t kBytesPerPenumbraSphere = 512;
  static constexpr size_t kBytesPerPenumbraTriangle = 256;
  static constexpr size_t kDefaultLimitBytes = size_t(12) << 30;

  // The budget every scene load gets (default kDefaultLimitBytes); the fuzz targets lower it.
  static void set_default_limit(size_t bytes);
  static size_t default_limit();

  explicit SceneBudget(size_t limit_bytes = default_limit()) : limit_(limit_bytes) {}

  // Charges `count` items of `bytes_each`; over the budget it throws a UserError at `where`
  // naming `what`. Overflow-safe for any count.
  void charge(uint64_t count, size_t bytes_each, const InputLocation& where, const std::string& what);
  size_t used() const { return used_; }
  size_t limit() const { return limit_; }

 private:
  size_t limit_;
  size_t used_ = 0;
};

}  // namespace frameless
