#pragma once
// Priority sampling (adaptive frameless rendering, Dayal et al. 2005, lever 4 of the motion
// issue): trace first where the picture is changing, in a scene with moving objects. A pixel whose new sample differs visibly
// from its last one (or shows another object) is marked hot, and so are its eight neighbours,
// since a moving edge or shadow reaches them next. Besides its pass in chunk order, each render
// thread sweeps its own pixels a second time and traces only the hot ones; a hot pixel that comes
// back unchanged cools by one step. So where objects move, shadows sweep or shading is
// stochastic, pixels are refreshed several times a pass, and where nothing changes the pass
// alone keeps them. Only while the camera stands still: while it moves every pixel ages, and
// time given to some is taken from the others (frameless_scheduler.cpp says what was measured).
//
// Any render thread marks (a neighbour may be another thread's pixel); only a pixel's owner
// cools it. Both are relaxed byte stores: a mark lost to a concurrent cooling costs one refresh.

#include <atomic>
#include <cstdint>
#include <memory>

namespace frameless::engine {

class SamplePriority {
 public:
  SamplePriority(int width, int height);

  // How many unchanged samples a hot pixel takes to cool.
  static constexpr uint8_t kHeat = 2;
  // An 8-bit channel moving by more than this between two samples is a change a viewer sees.
  static constexpr int kVisibleStep = 3;

  // Whether a pixel's sample changed visibly: another object, or a channel moved by more than
  // kVisibleStep. Colours are packed RGBA8.
  static bool changed(uint32_t old_rgba, uint32_t old_object, uint32_t new_rgba, uint32_t new_object);

  // The pixel changed: it and its eight neighbours become hot (a moving edge or shadow reaches
  // them next).
  void mark(uint32_t pixel);
  bool hot(uint32_t pixel) const { return heat_[pixel].load(std::memory_order_relaxed) != 0; }
  // The owner traced a hot pixel and it had not changed.
  void cool(uint32_t pixel) {
    const uint8_t h = heat_[pixel].load(std::memory_order_relaxed);
    if (h != 0) heat_[pixel].store(uint8_t(h - 1), std::memory_order_relaxed);
  }
  void clear();

  static constexpr size_t kBytesPerPixel = 1;

 private:
  int width_, height_;
  std::unique_ptr<std::atomic<uint8_t>[]> heat_;
};

}  // namespace frameless::engine
