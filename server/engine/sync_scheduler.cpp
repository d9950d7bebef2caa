#include "engine/sync_scheduler.h"

#include <chrono>
#include <thread>
#include <utility>

namespace frameless::engine {
namespace {

constexpr uint64_t kJobMask = 0xffffffffu;
constexpr uint64_t kNone = UINT64_MAX;

}  // namespace

SyncScheduler::SyncScheduler(const RenderTarget& target, int threads, const CameraState& camera,
                             const ViewSettings& settings, bool rest_when_converged, SyncCluster cluster)
    : Scheduler(threads),
      target_(target),
      rest_when_converged_(rest_when_converged),
      cluster_(std::move(cluster)),
      replica_threads_(size_t(threads)) {
  tiles_x_ = uint32_t((target.layout.width + kTileWidth - 1) / kTileWidth);
  uint32_t tiles_y = uint32_t((target.layout.height + kTileHeight - 1) / kTileHeight);
  jobs_ = make_jobs(tiles_x_ * tiles_y, threads);
  frame_.spec.camera = camera;
  frame_.spec.camera_version = target.controls.camera_version();
  frame_.spec.settings = settings;
  frame_camera_version_.store(target.controls.camera_version(), std::memory_order_relaxed);
  frame_settings_version_.store(target.controls.settings_version(), std::memory_order_relaxed);
  frame_.camera.emplace(camera.spec, target.layout.width, target.layout.height);
  announced_ = frame_.spec;
  if (cluster_.tickets && !cluster_.replica) cluster_.tickets->store(0);  // frame 0, job 0
}

uint64_t SyncScheduler::tickets_load() const {
  return cluster_.tickets ? cluster_.tickets->load() : work_.load(std::memory_order_relaxed);
}

uint64_t SyncScheduler::tickets_fetch_add() {
  return cluster_.tickets ? cluster_.tickets->fetch_add() : work_.fetch_add(1, std::memory_order_acq_rel);
}

void SyncScheduler::tickets_store(uint64_t value) {
  if (cluster_.tickets) cluster_.tickets->store(value);
  else work_.store(value, std::memory_order_release);
}

bool SyncScheduler::frame_is_current() const {
  return rest_when_converged_ && target_.scene.dynamic.empty() &&
         target_.controls.camera_version() == frame_camera_version_.load(std::memory_order_relaxed) &&
         target_.controls.settings_version() == frame_settings_version_.load(std::memory_order_relaxed);
}

bool SyncScheduler::resting(int thread) const {
  if (cluster_.replica)
    return replica_threads_[size_t(thread)].idle_at.load(std::memory_order_relaxed) ==
           known_frame_.load(std::memory_order_acquire);
  return resting_.load(std::memory_order_acquire) && frame_is_current();
}

uint32_t SyncScheduler::job_pixels(uint32_t index) const {
  const Job& job = jobs_[index];
  const int W = target_.layout.width, H = target_.layout.height;
  uint32_t n = 0;
  for (uint32_t t = job.first_tile; t < job.first_tile + job.tile_count; ++t) {
    const int x0 = int(t % tiles_x_) * kTileWidth, y0 = int(t / tiles_x_) * kTileHeight;
    n += uint32_t((std::min(x0 + kTileWidth, W) - x0) * (std::min(y0 + kTileHeight, H) - y0));
  }
  return n;
}

// Calls store(pixel index, RGBA8) for each pixel of the job: tile after tile, row by row, left
// to right (the order a job's pixels travel between ranks in).
template <class Store>
uint64_t SyncScheduler::trace_job(const FrameState& state, uint64_t frame, const Job& job, Store&& store,
                                  SampleContext& context) const {
  const int W = target_.layout.width, H = target_.layout.height;
  const ViewSettings& settings = state.spec.settings;
  const WhittedTracer tracer(target_.scene, settings.shadows);
  const PacketTracer packets(target_.scene, tracer);
  const Camera& camera = *state.camera;
  context.state.time = state.spec.time;
  context.state.isovalues = settings.isovalues;
  uint64_t pixels = 0;
  Ray ray[kPacketSize];
  PrimarySample sample[kPacketSize];
  for (uint32_t t = job.first_tile; t < job.first_tile + job.tile_count; ++t) {
    int x0 = int(t % tiles_x_) * kTileWidth, y0 = int(t / tiles_x_) * kTileHeight;
    for (int y = y0; y < std::min(y0 + kTileHeight, H); ++y) {
      for (int x = x0; x < std::min(x0 + kTileWidth, W); x += packets.width()) {
        int n = std::min(packets.width(), std::min(x0 + kTileWidth, W) - x);
        for (int k = 0; k < n; ++k) ray[k] = camera.ray(float(x + k) + 0.5f, float(y) + 0.5f);
        context.random.reseed(uint64_t(y) * uint64_t(W) + uint64_t(x), frame);
        packets.trace(ray, n, settings.shading, sample, context);
        for (int k = 0; k < n; ++k) store(uint32_t(y * W + x + k), pack_rgba8(sample[k].color));
        pixels += uint64_t(n);
      }
    }
  }
  return pixels;
}

uint64_t SyncScheduler::render_quantum(int thread, uint32_t) {
  if (cluster_.replica) return render_replica(thread);
  if (resting_.load(std::memory_order_acquire)) {
    // The frame shown is the picture of the current controls: nothing to do until they change.
    // The first thread to see a change starts the next frame.
    if (frame_is_current() || !resting_.exchange(false, std::memory_order_acq_rel)) return 0;
    start_frame(resting_frame_.load(std::memory_order_relaxed));
  }
  Framebuffer& fb = target_.framebuffer;
  uint64_t rendered = 0;
  for (;;) {
    // Look before taking a ticket, so threads waiting for the frame's last job do not keep
    // bumping the shared counter.
    if ((tickets_load() & kJobMask) >= jobs_.size()) return rendered;
    uint64_t ticket = tickets_fetch_add();
    uint64_t frame = ticket >> 32;
    uint32_t index = uint32_t(ticket & kJobMask);
    if (index >= jobs_.size()) return rendered;
    // An MPI window's ticket carries no memory order: wait (briefly, if at all) until this
    // process sees the frame state the thread that started the frame wrote before it.
    if (cluster_.tickets)
      while (announced_frame_.load(std::memory_order_acquire) < frame) std::this_thread::yield();
    auto start = std::chrono::steady_clock::now();
    const int back = fb.back();
    SampleContext context;
    const uint64_t pixels = trace_job(frame_, frame, jobs_[index],
                                      [&](uint32_t p, uint32_t rgba) { fb.store(back, fb.slot(p), rgba); }, context);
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

uint64_t SyncScheduler::render_replica(int thread) {
  ReplicaThread& me = replica_threads_[size_t(thread)];
  uint64_t rendered = 0;
  for (;;) {
    const uint64_t known = known_frame_.load(std::memory_order_acquire);
    auto idle = [&] {
      me.idle_at.store(known, std::memory_order_relaxed);
      return rendered;
    };
    if (known == kNone) return idle();
    uint64_t ticket;
    if (me.pending != kNone) {
      if ((me.pending >> 32) > known) return idle();  // its frame is still being announced
      ticket = std::exchange(me.pending, kNone);
    } else {
      const uint64_t seen = tickets_load();
      if ((seen >> 32) > known || (seen & kJobMask) >= jobs_.size()) return idle();
      ticket = tickets_fetch_add();
      if ((ticket >> 32) > known) {
        me.pending = ticket;  // a frame the front started and this rank will hear of next
        return idle();
      }
    }
    const uint64_t frame = ticket >> 32;
    const uint32_t index = uint32_t(ticket & kJobMask);
    if (index >= jobs_.size()) return idle();
    if (frame < known) continue;  // cannot be taken once the next frame is announced; never rendered
    const FrameState& state = replica_frames_[frame % 2];
    std::vector<uint32_t> pixels;
    pixels.reserve(job_pixels(index));
    SampleContext context;
    const uint64_t n =
        trace_job(state, frame, jobs_[index], [&](uint32_t, uint32_t rgba) { pixels.push_back(rgba); }, context);
    count(thread, context.counts, n);
    rendered += n;
    cluster_.job_done(frame, index, std::move(pixels), context.counts);
  }
}

bool SyncScheduler::remote_job_done(uint64_t frame, uint32_t index, const std::vector<uint32_t>& pixels) {
  if (!cluster_.tickets || cluster_.replica) return false;
  // A job of frame f is done only while f is the frame being rendered: it cannot finish before.
  if (announced_frame_.load(std::memory_order_acquire) != frame || index >= jobs_.size() ||
      pixels.size() != job_pixels(index))
    return false;
  Framebuffer& fb = target_.framebuffer;
  const int W = target_.layout.width, H = target_.layout.height;
  const int back = fb.back();
  const Job& job = jobs_[index];
  size_t i = 0;
  for (uint32_t t = job.first_tile; t < job.first_tile + job.tile_count; ++t) {
    int x0 = int(t % tiles_x_) * kTileWidth, y0 = int(t / tiles_x_) * kTileHeight;
    for (int y = y0; y < std::min(y0 + kTileHeight, H); ++y)
      for (int x = x0; x < std::min(x0 + kTileWidth, W); ++x) fb.store(back, fb.slot(uint32_t(y * W + x)), pixels[i++]);
  }
  if (jobs_done_.fetch_add(1, std::memory_order_acq_rel) + 1 == jobs_.size()) finish_frame(frame);
  return true;
}

bool SyncScheduler::start_replica_frame(const SyncFrame& frame) {
  const uint64_t known = known_frame_.load(std::memory_order_relaxed);
  if (!cluster_.replica || (known != kNone && frame.frame <= known)) return false;
  // Frame f - 2, which last used this state, is over: the front started f - 1 only after every
  // job of f - 2 was done, and f after every job of f - 1.
  FrameState& state = replica_frames_[frame.frame % 2];
  state.spec = frame;
  state.camera.emplace(frame.camera.spec, target_.layout.width, target_.layout.height);
  known_frame_.store(frame.frame, std::memory_order_release);
  return true;
}

SyncFrame SyncScheduler::current_frame() const {
  std::lock_guard lock(announced_mutex_);
  return announced_;
}

void SyncScheduler::finish_frame(uint64_t frame) {
  // Every job of `frame` is done and none of the next is out: this thread alone touches the
  // frame state now. Show the finished buffer, then start the next frame with the newest camera
  // unless it would be this one again.
  target_.framebuffer.publish_frame(frame_.spec.camera.sequence);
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
  frame_.spec.frame = frame;
  frame_.spec.camera = controls.camera(&frame_.spec.camera_version);
  frame_.camera.emplace(frame_.spec.camera.spec, target_.layout.width, target_.layout.height);
  frame_.spec.settings = controls.settings();
  frame_.spec.time = controls.scene_time();
  jobs_done_.store(0, std::memory_order_relaxed);
  {
    std::lock_guard lock(announced_mutex_);
    announced_ = frame_.spec;
  }
  announced_frame_.store(frame, std::memory_order_release);
  tickets_store(frame << 32);
}

}  // namespace frameless::engine
