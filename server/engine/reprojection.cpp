#include "engine/reprojection.h"

#include <bit>
#include <cmath>

namespace frameless::engine {

bool PointCache::load(uint32_t pixel, glm::vec3& p, uint32_t& kind, uint32_t& rgba) const {
  const std::atomic<uint32_t>* w = &words_[size_t(pixel) * kWords];
  kind = w[4].load(std::memory_order_relaxed);
  if (kind == kEmpty) return false;
  p = {std::bit_cast<float>(w[0].load(std::memory_order_relaxed)), std::bit_cast<float>(w[1].load(std::memory_order_relaxed)),
       std::bit_cast<float>(w[2].load(std::memory_order_relaxed))};
  rgba = w[3].load(std::memory_order_relaxed);
  return true;
}

uint64_t Reprojector::warp(const PointCache& cache, Framebuffer& fb, const Camera& to, uint32_t to_version) {
  const size_t n = size_t(width_) * size_t(height_);
  depth_.assign(n, kNone);
  color_.resize(n);
  before_.resize(n);
  // What each pixel shows now: a pixel is written only if it still shows this afterwards.
  for (uint32_t p = 0; p < n; ++p) before_[p] = fb.load_acquire(fb.slot(p));

  // Splat every sample to the pixel its point lands in, keeping the nearest.
  const glm::vec3 eye = to.spec().eye;
  for (uint32_t p = 0; p < n; ++p) {
    glm::vec3 point;
    uint32_t kind, rgba;
    if (!cache.load(p, point, kind, rgba)) continue;
    float x, y, z;
    if (!to.project(kind == PointCache::kBackground ? eye + point : point, x, y, z)) continue;
    if (!(x >= 0.0f && y >= 0.0f && x < float(width_) && y < float(height_))) continue;
    if (kind == PointCache::kBackground) z = kFar;
    const size_t q = size_t(y) * size_t(width_) + size_t(x);
    if (z < depth_[q]) depth_[q] = z, color_[q] = rgba;
  }

  // Cracks: a pixel no sample reached, between pixels that samples did (a surface seen closer
  // than before spreads over more pixels than it has samples), takes the farthest neighbour's
  // colour: where a front surface's edge uncovers what lies behind, that is the one behind.
  std::vector<uint32_t> filled;
  filled.reserve(n / 8);
  for (int y = 0; y < height_; ++y) {
    for (int x = 0; x < width_; ++x) {
      const size_t q = size_t(y) * size_t(width_) + size_t(x);
      if (depth_[q] != kNone) continue;
      float best = -1.0f;
      uint32_t color = 0;
      int neighbours = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if ((dx == 0 && dy == 0) || nx < 0 || ny < 0 || nx >= width_ || ny >= height_) continue;
          const float d = depth_[size_t(ny) * size_t(width_) + size_t(nx)];
          if (d == kNone) continue;
          ++neighbours;
          if (d > best) best = d, color = color_[size_t(ny) * size_t(width_) + size_t(nx)];
        }
      if (neighbours >= 3) filled.push_back(uint32_t(q)), color_[q] = color;
    }
  }

  // A pixel traced with this camera already keeps its traced value.
  auto fresh = [&](uint32_t p) { return int32_t(cache.camera(p) - to_version) >= 0; };
  uint64_t written = 0;
  for (uint32_t p = 0; p < n; ++p)
    if (depth_[p] != kNone && color_[p] != before_[p] && !fresh(p))
      written += fb.replace(fb.slot(p), before_[p], color_[p]);
  for (uint32_t q : filled) {
    if (color_[q] != before_[q] && !fresh(q)) written += fb.replace(fb.slot(q), before_[q], color_[q]);
    depth_[q] = kFar;  // not a hole any more
  }
  return written;
}

}  // namespace frameless::engine
