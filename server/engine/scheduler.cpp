#include "engine/scheduler.h"

namespace frameless::engine {

ViewStats Scheduler::stats() const {
  ViewStats s;
  for (const Counters& c : counters_) {
    uint64_t p = c.pixels.load(std::memory_order_relaxed);
    s.pixels += p;
    s.thread_pixels.push_back(p);
    s.rays.primary += c.primary.load(std::memory_order_relaxed);
    s.rays.shadow += c.shadow.load(std::memory_order_relaxed);
    s.rays.secondary += c.secondary.load(std::memory_order_relaxed);
    s.busy_seconds += double(c.busy_nanoseconds.load(std::memory_order_relaxed)) * 1e-9;
    s.reprojected += c.reprojected.load(std::memory_order_relaxed);
    const uint64_t prioritized = c.prioritized.load(std::memory_order_relaxed);
    s.prioritized += prioritized;
    s.thread_prioritized.push_back(prioritized);
  }
  s.frames = frames_.load(std::memory_order_relaxed);
  return s;
}

void Scheduler::count(int thread, const RayCounts& rays, uint64_t pixels) {
  Counters& c = counters_[size_t(thread)];
  c.pixels.fetch_add(pixels, std::memory_order_relaxed);
  c.primary.fetch_add(rays.primary, std::memory_order_relaxed);
  c.shadow.fetch_add(rays.shadow, std::memory_order_relaxed);
  c.secondary.fetch_add(rays.secondary, std::memory_order_relaxed);
}

}  // namespace frameless::engine
