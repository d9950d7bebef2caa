#pragma once
// Sync mode (section 2.1): whole frames of 32x4 tiles handed out as shrinking jobs by one
// atomic fetch-add; the thread finishing a frame's last job shows the back buffer and starts
// the next frame, so the last arrival is the (cheap) barrier. A frame that would equal the one
// just shown (same camera, settings and a still scene) is not started: the threads rest until
// the controls change.

#include <optional>

#include "engine/job_queue.h"
#include "engine/scheduler.h"

namespace frameless::engine {

class SyncScheduler final : public Scheduler {
 public:
  SyncScheduler(const RenderTarget& target, int threads, const CameraState& camera, const ViewSettings& settings,
                bool rest_when_converged = true);

  uint64_t render_quantum(int thread, uint32_t max_pixels) override;
  bool resting(int thread) const override;

 private:
  void finish_frame(uint64_t frame);
  void start_frame(uint64_t frame);
  bool frame_is_current() const;

  RenderTarget target_;
  bool rest_when_converged_;
  std::vector<Job> jobs_;
  uint32_t tiles_x_ = 0;
  std::atomic<uint64_t> work_{0};  // frame << 32 | next job
  std::atomic<uint32_t> jobs_done_{0};
  // Set by the thread that finished a frame identical to the next; cleared (once) by the
  // thread that starts the next frame after a change.
  std::atomic<bool> resting_{false};
  std::atomic<uint64_t> resting_frame_{0};
  // Written by the thread that starts a frame, before publishing it.
  CameraState frame_camera_;
  // Atomic: a resting thread compares them (frame_is_current) while the thread that won the
  // restart writes them in start_frame; its exchange then fails, but the read must not race.
  std::atomic<uint64_t> frame_camera_version_{0}, frame_settings_version_{0};
  std::optional<Camera> frame_camera_object_;
  ViewSettings frame_settings_;
  float frame_time_ = 0.0f;
};

}  // namespace frameless::engine
