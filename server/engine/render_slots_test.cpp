// The engine's side of an MPI job (cluster/), in one process: two Engines stand for two ranks,
// each rendering its own slots of the same View, and the test moves between them what the
// links would (chunks with their samples; sync frames, tickets and jobs).
#include <gtest/gtest.h>

#include <chrono>
#include <deque>
#include <mutex>
#include <thread>

#include "engine/engine.h"
#include "engine/test_scenes.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless::engine {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<const Scene> scene() { return shared_builtin_scene(); }

ViewConfig config(Mode mode, int w, int h) {
  ViewConfig c;
  c.mode = mode;
  c.width = w;
  c.height = h;
  c.settings.reproject = false;
  c.camera = {scene()->camera, 0};
  return c;
}

bool wait_until(const std::function<bool()>& done, std::chrono::seconds limit = 60s) {
  const auto deadline = std::chrono::steady_clock::now() + limit;
  while (!done())
    if (std::chrono::steady_clock::now() > deadline) return false;
    else std::this_thread::sleep_for(1ms);
  return true;
}

std::vector<uint32_t> still_rgba(const CameraSpec& camera, int w, int h) {
  return engine::still_rgba(*scene(), camera, w, h);
}

TEST(RenderSlots, EachRankTracesOnlyItsSlotsAndTheirChunksCompleteTheFrontsPicture) {
  const int w = 97, h = 61;
  Engine front(1, {0, 2}), replica(1, {1, 2});
  auto fv = front.create_view(scene(), config(Mode::frameless, w, h));
  auto rv = replica.create_view(scene(), config(Mode::frameless, w, h));
  ASSERT_TRUE(wait_until([&] { return front.resting_threads() == 1 && replica.resting_threads() == 1; }));
  const std::vector<ThreadChunks> parts = partition_chunks(fv->layout(), 2, fv->config().seed);
  EXPECT_EQ(fv->stats().pixels, parts[0].pixel_count) << "the front traced its own slot, once";
  EXPECT_EQ(rv->stats().pixels, parts[1].pixel_count) << "the replica traced its own slot, once";
  const std::vector<uint32_t> want = still_rgba(scene()->camera, w, h);
  EXPECT_EQ(count_differences(fv->read_image(), want), size_t(parts[1].pixel_count)) << "the replica's pixels are missing";

  // What a replica's link sends and the front's writes: each chunk's display words and samples.
  const Framebuffer& fb = rv->framebuffer();
  for (uint32_t c : parts[1].chunks) {
    const Chunk& chunk = rv->layout().chunks[c];
    for (uint32_t i = 0; i < chunk.size; ++i) {
      const uint32_t pixel = rv->layout().order[chunk.begin + i];
      glm::vec3 point;
      uint32_t kind = 0, sample = 0;
      ASSERT_TRUE(rv->points()->load(pixel, point, kind, sample)) << "pixel " << pixel << " has its sample";
      fv->store_remote_pixel(pixel, fb.load_acquire(fb.slot(pixel)), point, kind, sample, rv->points()->camera(pixel));
    }
    const uint64_t before = fv->chunk_version(c);
    fv->publish_remote_chunk(c, fb.chunk_oldest_camera(c), fb.chunk_newest_camera(c));
    EXPECT_EQ(fv->chunk_version(c), before + 1) << "readers see the chunk change";
  }
  EXPECT_EQ(count_differences(fv->read_image(), want), 0u);
  // The front's point cache now holds every pixel's sample (the warp and the deltas' geometry use it).
  for (uint32_t p = 0; p < uint32_t(w * h); ++p) {
    glm::vec3 point;
    uint32_t kind, sample;
    ASSERT_TRUE(fv->points()->load(p, point, kind, sample)) << "pixel " << p;
  }
}

// A sync View's tickets in one word both "ranks" take from, as the MPI window's are.
class SharedTickets final : public FrameTickets {
 public:
  uint64_t load() override { return value_.load(); }
  uint64_t fetch_add() override { return value_.fetch_add(1); }
  void store(uint64_t v) override { value_.store(v); }

 private:
  std::atomic<uint64_t> value_{0};
};

TEST(RenderSlots, SyncRanksTakeJobsFromOneCounterAndTheFrontShowsWholeFrames) {
  const int w = 131, h = 67;
  auto tickets = std::make_shared<SharedTickets>();
  std::mutex mutex;
  std::deque<std::tuple<uint64_t, uint32_t, std::vector<uint32_t>>> jobs;
  std::atomic<uint64_t> replica_jobs{0};

  Engine front(1, {0, 2}), replica(1, {1, 2});
  front.pause();  // first the replica alone: every job of the first frame is its
  ViewConfig fc = config(Mode::sync, w, h);
  fc.sync_cluster.tickets = tickets;
  auto fv = front.create_view(scene(), fc);
  ViewConfig rc = config(Mode::sync, w, h);
  rc.sync_cluster = {tickets, true, [&](uint64_t frame, uint32_t job, std::vector<uint32_t> pixels, const RayCounts&) {
                       std::lock_guard lock(mutex);
                       jobs.emplace_back(frame, job, std::move(pixels));
                       ++replica_jobs;
                     }};
  auto rv = replica.create_view(scene(), rc);

  // The links: the front's frames announced to the replica, the replica's jobs back.
  std::atomic<bool> stop{false};
  std::atomic<uint64_t> refused{0};
  std::thread link([&] {
    uint64_t told = UINT64_MAX;
    while (!stop.load()) {
      const SyncFrame f = fv->current_sync_frame();
      if (told == UINT64_MAX || f.frame > told) rv->start_replica_frame(f), told = f.frame;
      std::deque<std::tuple<uint64_t, uint32_t, std::vector<uint32_t>>> now;
      {
        std::lock_guard lock(mutex);
        now.swap(jobs);
      }
      for (auto& [frame, job, pixels] : now) refused += !fv->remote_job_done(frame, job, pixels);
      std::this_thread::sleep_for(200us);
    }
  });

  ASSERT_TRUE(wait_until([&] { return fv->frames_completed() >= 1; })) << "the replica's jobs finish the frame";
  EXPECT_EQ(count_differences(fv->read_image(), still_rgba(scene()->camera, w, h)), 0u);
  const uint64_t first_frame_jobs = replica_jobs.load();
  EXPECT_GT(first_frame_jobs, 0u);

  // Both ranks now, and the camera moves: frames go on completing, the last equals its still.
  front.resume();
  CameraSpec moved = scene()->camera;
  for (int i = 1; i <= 5; ++i) {
    moved.eye.x += 0.1f;
    // Counted before the camera goes in: the new camera's frame may be done before the next line.
    const uint64_t done = fv->frames_completed();
    fv->set_camera({moved, uint32_t(i)});
    ASSERT_TRUE(wait_until([&] { return fv->frames_completed() > done; })) << "a frame after camera " << i;
  }
  ASSERT_TRUE(wait_until([&] { return front.resting_threads() == 1; }));
  stop.store(true);
  link.join();
  EXPECT_EQ(count_differences(fv->read_image(), still_rgba(moved, w, h)), 0u);
  EXPECT_EQ(refused.load(), 0u) << "every job the replica rendered was one of the frame being rendered";
  EXPECT_GT(replica_jobs.load(), first_frame_jobs) << "the replica went on taking jobs beside the front";
  EXPECT_GT(fv->stats().pixels, 0u);
}

}  // namespace
}  // namespace frameless::engine
