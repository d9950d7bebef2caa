#pragma once
// Sync mode (section 2.1): whole frames of 32x4 tiles handed out as shrinking jobs by one
// atomic fetch-add; the thread finishing a frame's last job shows the back buffer and starts
// the next frame, so the last arrival is the (cheap) barrier. A frame that would equal the one
// just shown (same camera, settings and a still scene) is not started: the threads rest until
// the controls change.
//
// Across the ranks of an MPI job (cluster/) the counter is one word of an MPI window on rank 0,
// taken by MPI_Fetch_and_op (the paper's fetch-and-op, over the network), and the jobs are cut
// for every rank's threads. The front's scheduler counts the jobs other ranks finished (their
// pixels arrive through remote_job_done) and starts each frame; a replica's renders the frames
// the front announces (start_replica_frame) and hands each finished job's pixels on.

#include <functional>
#include <memory>
#include <mutex>
#include <optional>

#include "engine/job_queue.h"
#include "engine/scheduler.h"

namespace frameless::engine {

// A sync View's ticket counter (frame << 32 | next job), when it is not the scheduler's own.
class FrameTickets {
 public:
  virtual ~FrameTickets() = default;
  virtual uint64_t load() = 0;
  virtual uint64_t fetch_add() = 0;  // adds one; returns the value before
  virtual void store(uint64_t value) = 0;
};

// A sync View's part in an MPI job (none: one process).
struct SyncCluster {
  std::shared_ptr<FrameTickets> tickets;  // null: one process
  bool replica = false;                   // a rank other than the front
  // Replica: a job is rendered, its tiles' pixels (RGBA8, tile after tile, rows within a tile).
  std::function<void(uint64_t frame, uint32_t job, std::vector<uint32_t> pixels, const RayCounts& rays)> job_done;
};

// What a frame is rendered with.
struct SyncFrame {
  uint64_t frame = 0;
  CameraState camera;
  uint64_t camera_version = 0;  // the controls' (the front's)
  ViewSettings settings;
  float time = 0.0f;
};

class SyncScheduler final : public Scheduler {
 public:
  SyncScheduler(const RenderTarget& target, int threads, const CameraState& camera, const ViewSettings& settings,
                bool rest_when_converged = true, SyncCluster cluster = {});

  uint64_t render_quantum(int thread, uint32_t max_pixels) override;
  bool resting(int thread) const override;

  // --- an MPI job ---
  // Front: the frame being rendered now (the link tells the other ranks).
  SyncFrame current_frame() const;
  // Front: a job another rank rendered; false (nothing written) when it is no job of the
  // current frame or its pixel count is wrong.
  bool remote_job_done(uint64_t frame, uint32_t job, const std::vector<uint32_t>& pixels);
  // Replica: the front started this frame. Returns false if it is not newer than the last.
  bool start_replica_frame(const SyncFrame& frame);
  // The pixels of job `job` (its tiles, in order).
  uint32_t job_pixels(uint32_t job) const;

 private:
  struct FrameState {
    SyncFrame spec;
    std::optional<Camera> camera;
  };
  template <class Store>
  uint64_t trace_job(const FrameState& state, uint64_t frame, const Job& job, Store&& store, SampleContext& context) const;
  uint64_t render_replica(int thread);
  void job_finished(uint64_t frame);
  void finish_frame(uint64_t frame);
  void start_frame(uint64_t frame);
  bool frame_is_current() const;
  uint64_t tickets_load() const;
  uint64_t tickets_fetch_add();
  void tickets_store(uint64_t value);

  RenderTarget target_;
  bool rest_when_converged_;
  SyncCluster cluster_;
  std::vector<Job> jobs_;
  uint32_t tiles_x_ = 0;
  std::atomic<uint64_t> work_{0};  // frame << 32 | next job (one process)
  std::atomic<uint32_t> jobs_done_{0};
  // Set by the thread that finished a frame identical to the next; cleared (once) by the
  // thread that starts the next frame after a change.
  std::atomic<bool> resting_{false};
  std::atomic<uint64_t> resting_frame_{0};
  // Written by the thread that starts a frame, before publishing it.
  FrameState frame_;
  // Atomic: a resting thread compares them (frame_is_current) while the thread that won the
  // restart writes them in start_frame; its exchange then fails, but the read must not race.
  std::atomic<uint64_t> frame_camera_version_{0}, frame_settings_version_{0};
  mutable std::mutex announced_mutex_;
  SyncFrame announced_;  // front: a copy of frame_.spec for the link
  std::atomic<uint64_t> announced_frame_{0};  // frame_.spec.frame, stored after frame_ is written
  // Replica: the frames announced, by frame % 2 (frame f - 2 is over once f is announced), the
  // newest announced (UINT64_MAX: none yet), and per thread a ticket of a frame not announced yet
  // and the newest frame it found nothing more to do in.
  FrameState replica_frames_[2];
  std::atomic<uint64_t> known_frame_{UINT64_MAX};
  struct alignas(64) ReplicaThread {
    uint64_t pending = UINT64_MAX;
    std::atomic<uint64_t> idle_at{UINT64_MAX - 1};
  };
  std::vector<ReplicaThread> replica_threads_;
};

}  // namespace frameless::engine
