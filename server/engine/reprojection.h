#pragma once
// Reprojection of what is already rendered (the render cache of Walter, Drettakis and Parker,
// 1999; the paper's "future work"). Every traced pixel leaves a sample in the PointCache: the
// world point it hit (or, for the background, the direction it looked), and its colour. On a
// camera change one thread warps every sample into the new view, nearest first, fills cracks
// from their neighbours, and writes the result into the display; the render threads meanwhile
// trace the new view, and a traced pixel always wins over a warped one. Disocclusions (no
// sample lands there) keep what they showed until traced.

#include <atomic>
#include <bit>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "engine/framebuffer.h"
#include "scene/camera.h"

namespace frameless::engine {

// One sample per pixel, in relaxed atomic words: render threads write their own pixels' samples,
// the warping thread reads all of them. A sample read while being rewritten may mix two
// (one pixel of one warp off; the next trace fixes it), never anything undefined.
class PointCache {
 public:
  explicit PointCache(size_t pixels) : words_(pixels * kWords) {}
  static constexpr uint32_t kEmpty = 0, kSurface = 1, kBackground = 2;

  // camera: the low bits of the camera version the sample was traced with. A render thread
  // stores the sample before the pixel's display word (release), so a warp that read the word
  // (acquire) sees the sample's camera too.
  // Inline: a render thread stores every pixel it traces.
  void store(uint32_t pixel, glm::vec3 point_or_direction, uint32_t kind, uint32_t rgba, uint32_t camera) {
    std::atomic<uint32_t>* w = &words_[size_t(pixel) * kWords];
    w[5].store(camera, std::memory_order_relaxed);
    w[0].store(std::bit_cast<uint32_t>(point_or_direction.x), std::memory_order_relaxed);
    w[1].store(std::bit_cast<uint32_t>(point_or_direction.y), std::memory_order_relaxed);
    w[2].store(std::bit_cast<uint32_t>(point_or_direction.z), std::memory_order_relaxed);
    w[3].store(rgba, std::memory_order_relaxed);
    w[4].store(kind, std::memory_order_release);
  }
  // Asks for the pixel's words ahead of a store: render threads walk a chunk along its Hilbert
  // curve, which jumps between rows of this row-major cache where no hardware prefetcher follows.
  void prefetch_for_store(uint32_t pixel) const {
    const std::atomic<uint32_t>* w = &words_[size_t(pixel) * kWords];
    __builtin_prefetch(w, 1);
    __builtin_prefetch(w + kWords - 1, 1);  // 24 bytes may end in the next line
  }
  // False when the pixel holds no sample yet.
  bool load(uint32_t pixel, glm::vec3& point_or_direction, uint32_t& kind, uint32_t& rgba) const;
  uint32_t camera(uint32_t pixel) const { return words_[size_t(pixel) * kWords + 5].load(std::memory_order_relaxed); }
  size_t pixels() const { return words_.size() / kWords; }
  static constexpr size_t kBytesPerPixel = 6 * sizeof(uint32_t);

 private:
  static constexpr size_t kWords = 6;
  std::vector<std::atomic<uint32_t>> words_;
};

class Reprojector {
 public:
  Reprojector(int width, int height) : width_(width), height_(height) {}

  // Warps every cached sample into camera `to` (version to_version) and writes each pixel that
  // a sample (or a crack's neighbour) covers, unless a render thread traced that pixel with
  // this camera (or a newer one) or changed it since the warp read it. Returns the pixels
  // written. One thread at a time.
  uint64_t warp(const PointCache& cache, Framebuffer& framebuffer, const Camera& to, uint32_t to_version);

  // After the last warp, whether pixel p got no sample (a disocclusion or the image's edge).
  bool hole(uint32_t pixel) const { return pixel < depth_.size() && depth_[pixel] == kNone; }

  static constexpr size_t kBytesPerPixel = 3 * sizeof(float);

 private:
  static constexpr float kNone = HUGE_VALF;
  static constexpr float kFar = 1e30f;  // the background: behind everything

  int width_, height_;
  std::vector<float> depth_;
  std::vector<uint32_t> color_, before_;
};

}  // namespace frameless::engine
