#pragma once
// How a View's pixels are handed to the render threads. The Engine calls render_quantum for
// each thread in turn; a scheduler decides which pixels that thread traces, with which camera,
// and publishes them in the View's Framebuffer. Two exist: frameless (section 2.2 of the paper)
// and sync (section 2.1).

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/framebuffer.h"
#include "engine/reprojection.h"
#include "engine/view_controls.h"
#include "render/sample_context.h"
#include "scene/scene.h"

namespace frameless::engine {

struct ViewStats {
  uint64_t pixels = 0;  // pixel updates
  RayCounts rays;
  uint64_t frames = 0;  // sync: frames completed
  double busy_seconds = 0.0;  // sync: time threads spent inside jobs
  uint64_t reprojected = 0;  // frameless: pixels written by reprojection
  uint64_t prioritized = 0;  // frameless: of pixels, the re-traces of hot pixels (sample_priority.h)
  std::vector<uint64_t> thread_pixels, thread_prioritized;
};

// What a scheduler renders from and into; all owned by its View.
struct RenderTarget {
  const Scene& scene;
  const ViewControls& controls;
  Framebuffer& framebuffer;
  const ChunkLayout& layout;
};

class Scheduler {
 public:
  explicit Scheduler(int threads) : counters_(size_t(threads)) {}
  virtual ~Scheduler() = default;

  // Renders one quantum of `thread`'s pass, at most max_pixels, and whatever else the scheduler
  // traces beside it (frameless: hot pixels again); returns the pass's pixels rendered (0:
  // nothing to do).
  virtual uint64_t render_quantum(int thread, uint32_t max_pixels) = 0;
  // True when `thread` has nothing to render until the controls change (the picture it owns has
  // converged): the Engine then lets it sleep instead of spinning.
  virtual bool resting(int thread) const = 0;
  // Each pixel's last traced sample (frameless), or nothing (sync keeps none).
  virtual const PointCache* points() const { return nullptr; }
  ViewStats stats() const;

 protected:
  // Written by their thread, read by stats().
  struct alignas(64) Counters {
    std::atomic<uint64_t> pixels{0}, primary{0}, shadow{0}, secondary{0};
    std::atomic<uint64_t> busy_nanoseconds{0}, reprojected{0}, prioritized{0};
  };
  void count(int thread, const RayCounts& rays, uint64_t pixels);
  Counters& counters(int thread) { return counters_[size_t(thread)]; }
  std::atomic<uint64_t> frames_{0};

 private:
  std::vector<Counters> counters_;
};

}  // namespace frameless::engine
