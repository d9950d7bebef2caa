#pragma once
// A View is the unit of rendering: a camera (mailbox), render settings, a framebuffer that
// readers copy without ever blocking the renderers, and per-pixel state owned by the render
// threads. The Engine's threads render Views in quanta; readers (display, network) find what
// changed through per-chunk version counters.
//
// Two modes:
// - frameless (section 2.2): thread t owns the chunks partition_chunks dealt it, updates them
//   in its permuted order forever, picks up the newest camera after every quantum (a fraction of
//   its pixels), blends samples in (alpha), optionally with 4-position jitter;
// - sync (section 2.1): whole frames of 32x4 tiles handed out as shrinking jobs by one atomic
//   fetch-add; the thread finishing a frame's last job swaps the double buffer and starts the
//   next frame, so the last arrival is the (cheap) barrier.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "engine/camera_mailbox.h"
#include "engine/job_queue.h"
#include "engine/pixel_partition.h"
#include "render/packet_tracer.h"
#include "scene/scene.h"

namespace frameless::engine {

enum class Mode { frameless, sync };
const char* to_string(Mode mode);

struct ViewSettings {
  float blend_alpha = 1.0f;  // (0, 1]: pixel = alpha sample + (1 - alpha) pixel; 1 replaces
  bool jitter = false;       // frameless only: 4 sub-pixel positions, 2 traced per visit
  bool shadows = true;
  Shading shading = Shading::full;
  float camera_pickup_fraction = 0.02f;  // (0, 1]: of a thread's pixels between camera pickups

  std::string to_string() const;
};

struct ViewConfig {
  Mode mode = Mode::frameless;
  int width = 512;
  int height = 512;
  int chunk_size = 256;  // pixels per chunk along the Hilbert curve (a 16x16 square on 2^k images)
  uint64_t seed = 1;     // of the chunk permutations
  ViewSettings settings;
  CameraState camera;
};

// The four frameless anti-aliasing positions inside a pixel (a rotated grid), visited in the
// pairs {0, 3} and {1, 2}.
inline constexpr float kJitterPositions[4][2] = {{0.375f, 0.125f}, {0.875f, 0.375f}, {0.125f, 0.625f}, {0.625f, 0.875f}};

// What a render thread keeps for each of its pixels; no other thread touches it.
struct PixelState {
  glm::vec3 mean{0.0f};  // the running (exponentially weighted) mean: what is displayed
  glm::vec3 sub[4] = {};  // jitter sub-samples
  float variance = 0.0f;  // of the samples' luminance, weighted like the mean
  float depth = HUGE_VALF;
  uint32_t object = UINT32_MAX;
  float last_update = 0.0f;  // seconds since the View was made
  uint32_t visits = 0;
};

struct ViewStats {
  uint64_t pixels = 0;  // pixel updates
  RayCounts rays;
  uint64_t frames = 0;  // sync: frames completed
  double busy_seconds = 0.0;  // sync: time threads spent inside jobs
  std::vector<uint64_t> thread_pixels;
};

class View {
 public:
  // threads: how many render threads will render it (the Engine's count).
  View(std::shared_ptr<const Scene> scene, const ViewConfig& config, int threads);
  View(const View&) = delete;
  View& operator=(const View&) = delete;

  // --- steering (any thread) ---
  void set_camera(const CameraState& camera) { camera_.store(camera); }
  CameraState camera() const { return camera_.load(); }
  void set_settings(const ViewSettings& settings);
  ViewSettings settings() const;

  // The scene's clock, which places dynamic objects: seconds since the View was made, unless
  // pinned to one time (tests, a paused animation). Frameless samples read it per quantum, sync
  // frames once per frame.
  void pin_scene_time(float seconds) { pinned_time_.store(seconds, std::memory_order_relaxed); }
  void unpin_scene_time() { pinned_time_.store(NAN, std::memory_order_relaxed); }
  float scene_time() const;

  // --- reading (any thread, never blocks the renderers) ---
  Mode mode() const { return mode_; }
  int width() const { return layout_.width; }
  int height() const { return layout_.height; }
  const ChunkLayout& layout() const { return layout_; }
  const Scene& scene() const { return *scene_; }
  // Bumped (release) after the chunk's pixels were written; compare with an earlier read.
  uint64_t chunk_version(uint32_t chunk) const { return chunk_version_[chunk].load(std::memory_order_acquire); }
  // The camera sequence the chunk's newest pixels were traced with.
  uint32_t chunk_camera_sequence(uint32_t chunk) const {
    return chunk_camera_[chunk].load(std::memory_order_relaxed);
  }
  // The whole image as row-major RGBA8.
  std::vector<uint32_t> read_image() const;
  // count pixels of row y from column x, RGBA8.
  void read_row(int x, int y, int count, uint32_t* out) const;
  // With square chunks of tile_size x tile_size (the default), the display is stored tile by
  // tile, so a tile is one contiguous run of memory for the renderer writing it and for the
  // network reading it. Then read_tile copies tile (tx, ty) row by row, w x h RGBA8 words.
  bool stored_in_tiles(int tile_size) const { return tile_side_ == tile_size; }
  void read_tile(int tx, int ty, int w, int h, uint32_t* out) const;
  // Sync mode: frames finished so far. A reader that copies across a change of this number may
  // hold rows of two frames, and copies again.
  uint64_t frames_completed() const { return frames_completed_.load(std::memory_order_acquire); }
  ViewStats stats() const;
  // The bytes a View of this configuration allocates, known before building one: the service
  // admits sessions and resolutions against its memory budget with it.
  static size_t memory_bytes(const ViewConfig& config);

  // --- rendering (the Engine's threads) ---
  // Renders one quantum as thread `thread`: frameless, up to max_pixels of its pixels (fewer
  // when the camera-pickup fraction is smaller); sync, jobs until the current frame has none
  // left or this thread finished it. Returns the pixels rendered (0: nothing to do).
  uint64_t render_quantum(int thread, uint32_t max_pixels);

  // The pixel state of thread t's pixels, in its visit order, with their pixel indices. Only
  // while no thread renders this View (tests, after Engine::pause()).
  const std::vector<PixelState>& pixel_state(int thread) const { return workers_[size_t(thread)].state; }
  const std::vector<uint32_t>& pixel_indices(int thread) const { return workers_[size_t(thread)].pixels; }
  uint32_t thread_pixel_count(int thread) const { return uint32_t(workers_[size_t(thread)].pixels.size()); }

 private:
  struct alignas(64) Worker {
    std::vector<uint32_t> pixels;        // pixel indices in visit order, chunk after chunk
    std::vector<uint32_t> slots;         // their display slots
    std::vector<uint32_t> span_chunk;    // chunk id of each span
    std::vector<uint32_t> span_begin;    // offset in pixels of each span, plus one past the end
    std::vector<PixelState> state;       // parallel to pixels
    size_t cursor = 0;
    size_t span = 0;
    uint64_t camera_version = UINT64_MAX;
    CameraState camera_state;
    std::optional<Camera> camera;
    // Written by the owner, read by stats().
    std::atomic<uint64_t> pixels_done{0}, primary{0}, shadow{0}, secondary{0};
    std::atomic<uint64_t> busy_nanoseconds{0};
  };

  uint64_t render_frameless(int thread, uint32_t max_pixels);
  uint64_t render_sync(int thread);
  void finish_frame(uint64_t frame);
  void publish(Worker& w, const RayCounts& rays, uint64_t pixels);

  std::shared_ptr<const Scene> scene_;
  Mode mode_;
  ChunkLayout layout_;
  CameraMailbox camera_;
  std::chrono::steady_clock::time_point epoch_ = std::chrono::steady_clock::now();
  std::atomic<float> pinned_time_{NAN};
  float frame_time_ = 0.0f;  // sync: the scene time of the frame being rendered

  std::atomic<float> alpha_;
  std::atomic<bool> jitter_, shadows_;
  std::atomic<Shading> shading_;
  std::atomic<float> pickup_fraction_;

  // Display: buffer 0 in frameless mode; sync renders into 1 - front while front is shown.
  // Pixel p lives in slot slot_[p]: tile-major for square chunks, row-major otherwise.
  std::vector<std::atomic<uint32_t>> display_[2];
  std::vector<uint32_t> slot_;
  int tile_side_ = 0;  // 0: row-major
  int tiles_x_display_ = 0;
  std::atomic<int> front_{0};
  std::unique_ptr<std::atomic<uint64_t>[]> chunk_version_;
  std::unique_ptr<std::atomic<uint32_t>[]> chunk_camera_;
  std::vector<Worker> workers_;

  // Sync mode: the frame in flight.
  std::vector<Job> jobs_;
  uint32_t tiles_x_ = 0;
  std::atomic<uint64_t> work_{0};  // frame << 32 | next job
  std::atomic<uint32_t> jobs_done_{0};
  std::atomic<uint64_t> frames_completed_{0};
  CameraState frame_camera_;     // written by the thread that starts a frame, before publishing it
  std::optional<Camera> frame_camera_object_;
  ViewSettings frame_settings_;
};

}  // namespace frameless::engine
