#pragma once
// Frameless mode (section 2.2): thread t owns the chunks partition_chunks dealt it and updates
// them in its permuted order forever, picking up the newest camera and settings after every
// quantum (a fraction of its pixels), blending samples in (alpha), optionally with 4-position
// jitter. History is kept only where a pixel still shows the same surface point: where the
// camera or an object moved, the pixel starts over from the new sample.
//
// On a camera change the first thread to see it warps what is rendered into the new view
// (reprojection.h). A thread whose pixels have all been traced with the current camera and
// settings, enough times to have converged, rests until something changes.

#include <chrono>
#include <mutex>
#include <optional>

#include "engine/reprojection.h"
#include "engine/sample_priority.h"
#include "engine/warp_pacer.h"
#include "engine/scheduler.h"
#include "util/splitmix64.h"

namespace frameless::engine {

// The four frameless anti-aliasing positions inside a pixel (a rotated grid), visited in the
// pairs {0, 3} and {1, 2}.
inline constexpr float kJitterPositions[4][2] = {{0.375f, 0.125f}, {0.875f, 0.375f}, {0.125f, 0.625f}, {0.625f, 0.875f}};

// What a render thread keeps for each of its pixels; no other thread touches it. The jitter
// sub-samples are kept apart (JitterSamples), so a pass without jitter streams 68 bytes a pixel
// through the cache, not 116.
struct PixelState {
  glm::vec3 mean{0.0f};   // the running (exponentially weighted) mean: what is displayed
  // The world point (for the background, the direction) and object the last sample at each
  // jitter pair's position hit ([0] without jitter): the next sample there is compared with it.
  glm::vec3 point[2] = {};
  uint32_t object_of[2] = {UINT32_MAX, UINT32_MAX};
  float variance = 0.0f;  // of the samples' luminance, weighted like the mean
  float depth = HUGE_VALF;
  uint32_t object = UINT32_MAX;
  float last_update = 0.0f;  // seconds since the View was made
  uint32_t visits = 0;       // since the history last started over
  uint32_t traces = 0;       // ever, hot re-traces included (0: mean and object are no sample's yet)
};

// A pixel's samples at the four jitter positions, the latest of each.
struct JitterSamples {
  glm::vec3 sub[4] = {};
};

// Passes over its pixels a thread makes with unchanged controls before its picture can no
// longer change (to within a quarter of an 8-bit step): 1, 2 with jitter (4 positions, 2 a
// visit), and with blending as many as the old value's weight (1 - alpha)^k needs to fall
// below 1/1024.
uint32_t passes_to_converge(const ViewSettings& settings);

class FramelessScheduler final : public Scheduler {
 public:
  // threads: the render slots the pixels are dealt to; pixel state is kept for the local_count
  // slots from first_local only (an MPI rank renders only its own; -1: all).
  FramelessScheduler(const RenderTarget& target, int threads, uint64_t seed, bool rest_when_converged = true,
                     int first_local = 0, int local_count = -1, bool reshuffle_each_pass = false,
                     bool coarse_while_moving = false);

  uint64_t render_quantum(int thread, uint32_t max_pixels) override;
  bool resting(int thread) const override;
  const PointCache* points() const override { return &points_; }
  // A sample another MPI rank traced, for the warp and the geometry of deltas.
  void store_remote_sample(uint32_t pixel, glm::vec3 point, uint32_t kind, uint32_t rgba, uint32_t camera) {
    points_.store(pixel, point, kind, rgba, camera);
  }

  // Only while no thread renders (tests, after Engine::pause()).
  const std::vector<PixelState>& pixel_state(int thread) const { return workers_[size_t(thread)].state; }
  const std::vector<uint32_t>& pixel_indices(int thread) const { return workers_[size_t(thread)].pixels; }
  static size_t bytes_per_pixel();

 private:
  struct alignas(64) Worker {
    std::vector<uint32_t> pixels;        // pixel indices in visit order, chunk after chunk
    std::vector<uint32_t> slots;         // their display slots
    std::vector<uint32_t> coords;        // their x | y << 16 (no division per traced pixel)
    std::vector<uint32_t> span_chunk;    // chunk id of each span
    std::vector<uint32_t> span_begin;    // offset in pixels of each span, plus one past the end
    std::vector<uint32_t> span_oldest;   // the oldest camera among the span's pixels of its last whole pass
    std::vector<uint32_t> span_published;  // the oldest camera its chunk was last published with
    std::vector<PixelState> state;       // parallel to pixels
    std::vector<JitterSamples> jitter;   // parallel to pixels
    size_t cursor = 0;
    size_t hot_cursor = 0;  // the hot sweep's position in pixels
    uint64_t pixels_with_camera = 0;  // of its pass, traced since it last picked up a camera
    size_t span = 0;
    std::vector<uint32_t> visit;  // the spans in the order this pass visits them
    size_t visit_index = 0;       // span == visit[visit_index]
    SplitMix64 order_random;      // the next pass's order (reshuffle_each_pass)
    uint32_t pass_oldest = 0;  // the oldest camera used so far in this pass over the current span
    uint64_t camera_version = UINT64_MAX, settings_version = UINT64_MAX;
    CameraState camera_state;
    std::optional<Camera> camera;
    uint64_t unchanged_pixels = 0;  // traced since the controls last changed
    // With a fresh order each pass or coarse passes, consecutive traces cover every pixel only
    // from a pass's start: unchanged_pixels counts from the first pass boundary after a change.
    bool counting_from_boundary = true;
    std::atomic<bool> resting{false};
  };

  void reproject_if_first(uint64_t camera_version, int thread);

  RenderTarget target_;
  bool rest_when_converged_;
  bool reshuffle_each_pass_;
  bool coarse_while_moving_;  // square chunks only: a 2x2 block never leaves its chunk
  std::vector<Worker> workers_;
  PointCache points_;
  Reprojector reprojector_;
  SamplePriority priority_;
  std::atomic<uint64_t> reprojected_version_{0};  // the camera version last warped to
  // Serializes warps (the Reprojector's scratch is one): a thread that finds a warp running
  // goes on tracing, and a later quantum catches up to the newest camera.
  std::mutex warp_mutex_;
  WarpPacer warp_pacer_;  // guarded by warp_mutex_
};

}  // namespace frameless::engine
