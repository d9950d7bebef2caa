#pragma once
// A View is the unit of rendering: its controls (camera, settings, scene clock), a Framebuffer
// that readers copy without ever blocking the renderers, and a Scheduler that hands its pixels
// to the Engine's threads in quanta:
// - frameless (frameless_scheduler.h, section 2.2): each thread owns a static set of chunks
//   and updates them asynchronously, reprojecting what is rendered on a camera change;
// - sync (sync_scheduler.h, section 2.1): whole frames as shrinking jobs, double-buffered.
// Readers find what changed through the Framebuffer's per-chunk versions.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "engine/framebuffer.h"
#include "engine/frameless_scheduler.h"
#include "engine/pixel_partition.h"
#include "engine/scheduler.h"
#include "engine/sync_scheduler.h"
#include "engine/view_controls.h"
#include "scene/scene.h"

namespace frameless::engine {

enum class Mode { frameless, sync };
const char* to_string(Mode mode);

struct ViewConfig {
  Mode mode = Mode::frameless;
  int width = 512;
  int height = 512;
  int chunk_size = 256;  // pixels per chunk along the Hilbert curve (a 16x16 square on 2^k images)
  uint64_t seed = 1;     // of the chunk permutations
  // Frameless: each thread visits its chunks in a fresh random order every pass, rather than in
  // one permutation forever (section 2.2's order; the motion-quality issue's lever 3).
  bool reshuffle_each_pass = false;
  // Frameless, square chunks: while the camera has not stood for a pass, trace one pixel of each
  // 2x2 block and show it on all four (a pass in a quarter of the time), then refine (lever 6).
  bool coarse_while_moving = false;
  // Stop rendering once the picture cannot change (until the controls do). Off for benchmarks,
  // which measure how fast the threads render, not what a still picture costs.
  bool rest_when_converged = true;
  ViewSettings settings;
  CameraState camera;
  // The scene clock's reading when the View is made (an MPI rank's replica of a View: the front's).
  float clock_start = 0.0f;
  // Sync mode in an MPI job (sync_scheduler.h); empty in one process.
  SyncCluster sync_cluster;
};

class View {
 public:
  // threads: how many render slots its pixels are partitioned into (the Engine's threads, or
  // every rank's in an MPI job); of those, this process renders local_count from first_local
  // (-1: all), and keeps frameless pixel state for those only.
  View(std::shared_ptr<const Scene> scene, const ViewConfig& config, int threads, int first_local = 0,
       int local_count = -1);
  View(const View&) = delete;
  View& operator=(const View&) = delete;

  // --- steering (any thread) ---
  void set_camera(const CameraState& camera) { controls_.set_camera(camera); }
  CameraState camera(uint64_t* version = nullptr) const { return controls_.camera(version); }
  // Bumped by every set_camera (by 2); the point cache keeps its low 32 bits per sample.
  uint64_t camera_version() const { return controls_.camera_version(); }
  void set_settings(const ViewSettings& settings) { controls_.set_settings(settings); }
  ViewSettings settings() const { return controls_.settings(); }
  // The scene's clock (view_controls.h): frameless samples read it per quantum, sync frames
  // once per frame.
  void pin_scene_time(float seconds) { controls_.pin_scene_time(seconds); }
  void unpin_scene_time() { controls_.unpin_scene_time(); }
  float scene_time() const { return controls_.scene_time(); }
  float pinned_scene_time() const { return controls_.pinned_scene_time(); }
  // Seconds on the scene clock's wall time since the View was made (its clock_start included).
  float clock_seconds() const { return controls_.seconds(); }
  // An Engine's View wakes the Engine's resting threads when its controls change.
  void set_signal(WorkSignal* signal) { controls_.set_signal(signal); }

  // --- reading (any thread, never blocks the renderers) ---
  Mode mode() const { return mode_; }
  // What the View was made with (its first camera and settings; the controls hold the current).
  const ViewConfig& config() const { return config_; }
  uint64_t settings_version() const { return controls_.settings_version(); }
  int width() const { return layout_.width; }
  int height() const { return layout_.height; }
  const ChunkLayout& layout() const { return layout_; }
  const Scene& scene() const { return *scene_; }
  const Framebuffer& framebuffer() const { return framebuffer_; }
  uint64_t chunk_version(uint32_t chunk) const { return framebuffer_.chunk_version(chunk); }
  // The newest camera sequence the chunk's pixels were traced (or reprojected) with.
  uint32_t chunk_camera_sequence(uint32_t chunk) const { return framebuffer_.chunk_newest_camera(chunk); }
  // The whole image as row-major RGBA8.
  std::vector<uint32_t> read_image() const { return framebuffer_.read_image(); }
  uint64_t frames_completed() const { return framebuffer_.frames_completed(); }
  ViewStats stats() const;
  // Pixels and rays other MPI ranks rendered of this View (their reports reach the front).
  void add_remote_work(uint64_t pixels, const RayCounts& rays);
  // Frameless: each pixel's last traced sample, its world point and camera version (see
  // ViewControls::camera_at); sync: nothing.
  const PointCache* points() const { return scheduler_->points(); }
  std::optional<CameraSpec> camera_at(uint32_t version) const { return controls_.camera_at(version); }
  // The bytes a View of this configuration allocates, known before building one: the service
  // admits sessions and resolutions against its memory budget with it.
  static size_t memory_bytes(const ViewConfig& config);

  // --- pixels rendered elsewhere (an MPI front's link thread) ---
  // Frameless: stores pixel's display word and last sample (world point or direction, kind,
  // sample colour, camera version of the front's numbering) as its own render thread would.
  void store_remote_pixel(uint32_t pixel, uint32_t display, glm::vec3 point, uint32_t kind, uint32_t sample,
                          uint32_t camera_version);
  // Frameless: the chunk's pixels are written (readers see a new version).
  void publish_remote_chunk(uint32_t chunk, uint32_t oldest_camera, uint32_t newest_camera) {
    framebuffer_.publish_chunk(chunk, oldest_camera, newest_camera);
  }
  // Sync: a job another rank rendered (false: not a job of the current frame; nothing written).
  bool remote_job_done(uint64_t frame, uint32_t job, const std::vector<uint32_t>& pixels) {
    return mode_ == Mode::sync && sync().remote_job_done(frame, job, pixels);
  }
  // Sync, front: the frame being rendered now.
  SyncFrame current_sync_frame() const { return static_cast<const SyncScheduler&>(*scheduler_).current_frame(); }
  // Sync, replica: the front started this frame; the render threads take its jobs.
  void start_replica_frame(const SyncFrame& frame) {
    if (mode_ == Mode::sync && sync().start_replica_frame(frame)) controls_.wake();
  }

  // --- rendering (the Engine's threads) ---
  // Renders one quantum as thread `thread`; returns the pixels rendered (0: nothing to do).
  uint64_t render_quantum(int thread, uint32_t max_pixels) { return scheduler_->render_quantum(thread, max_pixels); }
  // Nothing for this thread to render until the controls change.
  bool resting(int thread) const { return scheduler_->resting(thread); }

  // Frameless pixel state of thread t's pixels, in its visit order, with their pixel indices.
  // Only while no thread renders this View (tests, after Engine::pause()).
  const std::vector<PixelState>& pixel_state(int thread) const { return frameless().pixel_state(thread); }
  const std::vector<uint32_t>& pixel_indices(int thread) const { return frameless().pixel_indices(thread); }
  uint32_t thread_pixel_count(int thread) const { return uint32_t(pixel_indices(thread).size()); }

 private:
  const FramelessScheduler& frameless() const;
  SyncScheduler& sync() { return static_cast<SyncScheduler&>(*scheduler_); }

  std::shared_ptr<const Scene> scene_;
  ViewConfig config_;
  Mode mode_;
  ChunkLayout layout_;
  ViewControls controls_;
  Framebuffer framebuffer_;
  std::unique_ptr<Scheduler> scheduler_;
  std::atomic<uint64_t> remote_pixels_{0}, remote_primary_{0}, remote_shadow_{0}, remote_secondary_{0};
};

}  // namespace frameless::engine
