#include "engine/sample_priority.h"

#include <cstdlib>

namespace frameless::engine {

SamplePriority::SamplePriority(int width, int height)
    : width_(width), height_(height), heat_(new std::atomic<uint8_t>[size_t(width) * size_t(height)]) {
  clear();
}

bool SamplePriority::changed(uint32_t old_rgba, uint32_t old_object, uint32_t new_rgba, uint32_t new_object) {
  if (old_object != new_object) return true;
  for (int shift = 0; shift < 24; shift += 8) {
    const int a = int((old_rgba >> shift) & 0xffu), b = int((new_rgba >> shift) & 0xffu);
    if (std::abs(a - b) > kVisibleStep) return true;
  }
  return false;
}

void SamplePriority::mark(uint32_t pixel) {
  const int x = int(pixel % uint32_t(width_)), y = int(pixel / uint32_t(width_));
  const int x0 = x > 0 ? x - 1 : x, x1 = x + 1 < width_ ? x + 1 : x;
  const int y0 = y > 0 ? y - 1 : y, y1 = y + 1 < height_ ? y + 1 : y;
  for (int yy = y0; yy <= y1; ++yy)
    for (int xx = x0; xx <= x1; ++xx) heat_[size_t(yy) * size_t(width_) + size_t(xx)].store(kHeat, std::memory_order_relaxed);
}

void SamplePriority::clear() {
  const size_t n = size_t(width_) * size_t(height_);
  for (size_t i = 0; i < n; ++i) heat_[i].store(0, std::memory_order_relaxed);
}

}  // namespace frameless::engine
