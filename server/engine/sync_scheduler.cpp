#include "engine/sync_scheduler.h"

#include <chrono>

namespace frameless::engine {

SyncScheduler::SyncScheduler(const RenderTarget& target, int threads, const CameraState& camera,
                             const ViewSettings& settings, bool rest_when_converged)
    : Scheduler(threads), target_(target), rest_when_converged_(rest_when_converged) {
  tiles_x_ = uint32_t((target.layout.width + kTileWidth - 1) / kTileWidth);
  uint32_t tiles_y = uint32_t((target.layout.height + kTileHeight - 1) / kTileHeight);
  jobs_ = make_jobs(tiles_x_ * tiles_y, threads);
  frame_camera_ = camera;
  frame_camera_version_.store(target.controls.camera_version(), std::memory_order_relaxed);
  frame_settings_version_.store(target.controls.settings_version(), std::memory_order_relaxed);
  frame_camera_object_.emplace(frame_camera_.spec, target.layout.width, target.layout.height);
  frame_settings_ = settings;
  frame_time_ = 0.0f;
}

bool SyncScheduler::frame_is_current() const {
  return rest_when_converged_ && target_.scene.dynamic.empty() &&
         target_.controls.camera_version() == frame_camera_version_.load(std::memory_order_relaxed) &&
         target_.controls.settings_version() == frame_settings_version_.load(std::memory_order_relaxed);
}

bool SyncScheduler::resting(int) const { return resting_.load(std::memory_order_acquire) && frame_is_current(); }

uint64_t SyncScheduler::render_quantum(int thread, uint32_t) {
  if (resting_.load(std::memory_order_acquire)) {
    // The frame shown is the picture of the current controls: nothing to do until they change.
    // The first thread to see a change starts the next frame.
    if (frame_is_current() || !resting_.exchange(false, std::memory_order_acq_rel)) return 0;
    start_frame(resting_frame_.load(std::memory_order_relaxed));
  }
  Framebuffer& fb = target_.framebuffer;
  const int W = target_.layout.width, H = target_.layout.height;
  uint64_t rendered = 0;
  for (;;) {
    // Look before taking a ticket, so threads waiting for the frame's last job do not keep
    // bumping the shared counter.
    if ((work_.load(std::memory_order_relaxed) & 0xffffffffu) >= jobs_.size()) return rendered;
    uint64_t ticket = work_.fetch_add(1, std::memory_order_acq_rel);
    uint64_t frame = ticket >> 32;
    uint32_t index = uint32_t(ticket & 0xffffffffu);
    if (index >= jobs_.size()) return rendered;
    auto start = std::chrono::steady_clock::now();
    const WhittedTracer tracer(target_.scene, frame_settings_.shadows);
    const PacketTracer packets(target_.scene, tracer);
    const Camera& camera = *frame_camera_object_;
    const int back = fb.back();
    SampleContext context;
    context.state.time = frame_time_;
    context.state.isovalues = frame_settings_.isovalues;
    uint64_t pixels = 0;
    Ray ray[kPacketSize];
    PrimarySample sample[kPacketSize];
    const Job& job = jobs_[index];
    for (uint32_t t = job.first_tile; t < job.first_tile + job.tile_count; ++t) {
      int x0 = int(t % tiles_x_) * kTileWidth, y0 = int(t / tiles_x_) * kTileHeight;
      for (int y = y0; y < std::min(y0 + kTileHeight, H); ++y) {
        for (int x = x0; x < std::min(x0 + kTileWidth, W); x += kPacketSize) {
          int n = std::min(kPacketSize, std::min(x0 + kTileWidth, W) - x);
          for (int k = 0; k < n; ++k) ray[k] = camera.ray(float(x + k) + 0.5f, float(y) + 0.5f);
          context.random.reseed(uint64_t(y) * uint64_t(W) + uint64_t(x), frame);
          packets.trace(ray, n, frame_settings_.shading, sample, context);
          for (int k = 0; k < n; ++k)
            fb.store(back, fb.slot(uint32_t(y * W + x + k)), pack_rgba8(sample[k].color));
          pixels += uint64_t(n);
        }
      }
    }
    counters(thread).busy_nanoseconds.fetch_add(
        uint64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - start).count()),
        std::memory_order_relaxed);
    count(thread, context.counts, pixels);
    rendered += pixels;
    if (jobs_done_.fetch_add(1, std::memory_order_acq_rel) + 1 == jobs_.size()) {
      finish_frame(frame);
      return rendered;  // back to the Engine between frames, so pause() and other Views get their turn
    }
  }
}

void SyncScheduler::finish_frame(uint64_t frame) {
  // Every job of `frame` is done and none of the next is out: this thread alone touches the
  // frame state now. Show the finished buffer, then start the next frame with the newest camera
  // unless it would be this one again.
  target_.framebuffer.publish_frame(frame_camera_.sequence);
  frames_.fetch_add(1, std::memory_order_relaxed);
  if (frame_is_current()) {
    resting_frame_.store(frame + 1, std::memory_order_relaxed);
    resting_.store(true, std::memory_order_release);
    return;
  }
  start_frame(frame + 1);
}

void SyncScheduler::start_frame(uint64_t frame) {
  const ViewControls& controls = target_.controls;
  const uint64_t camera_version = controls.camera_version(), settings_version = controls.settings_version();
  frame_camera_version_.store(camera_version, std::memory_order_relaxed);
  frame_settings_version_.store(settings_version, std::memory_order_relaxed);
  frame_camera_ = controls.camera();
  frame_camera_object_.emplace(frame_camera_.spec, target_.layout.width, target_.layout.height);
  frame_settings_ = controls.settings();
  frame_time_ = controls.scene_time();
  jobs_done_.store(0, std::memory_order_relaxed);
  work_.store(frame << 32, std::memory_order_release);
}

}  // namespace frameless::engine
