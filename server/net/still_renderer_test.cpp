// Stills for clients: the PNG a StillRenderer hands back holds exactly render_still's picture,
// a cancelled still is dropped, and the queue is bounded.
#include "net/still_renderer.h"

#include <gtest/gtest.h>

#include <condition_variable>
#include <filesystem>
#include <fstream>
#include <mutex>

#include "formats/scene_file.h"

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<const Scene> scene() { return shared_builtin_scene(); }

// The owner's thread, as a queue the test drains.
struct Posted {
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<std::function<void()>> jobs;
  StillRenderer::Post post() {
    return [this](std::function<void()> f) {
      std::lock_guard lock(mutex);
      jobs.push_back(std::move(f));
      cv.notify_all();
    };
  }
  bool wait_for(size_t count) {
    std::unique_lock lock(mutex);
    return cv.wait_for(lock, 120s, [&] { return jobs.size() >= count; });
  }
};

StillRenderer::Request request(int width, int height, int samples) {
  StillRenderer::Request r;
  r.scene = scene();
  r.camera = scene()->camera;
  r.settings.width = width;
  r.settings.height = height;
  r.settings.samples_per_pixel = samples;
  return r;
}

TEST(StillRenderer, ThePngHoldsRenderStillsPicture) {
  Posted owner;
  StillRenderer stills(owner.post(), 2);
  std::optional<StillRenderer::Result> got;
  auto progress = stills.submit(request(40, 30, 4), [&](StillRenderer::Result r) { got = std::move(r); });
  ASSERT_TRUE(progress);
  ASSERT_TRUE(owner.wait_for(1)) << "no still in two minutes";
  owner.jobs[0]();
  ASSERT_TRUE(got);
  EXPECT_EQ(progress->rows_done.load(), 30);
  EXPECT_GT(got->still.rays.total(), 40u * 30u * 4u - 1);
  // Read back through a file, as a client's PNG decoder would.
  auto path = std::filesystem::temp_directory_path() / "frameless_still_renderer_test.png";
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(got->png.data()), std::streamsize(got->png.size()));
  Image decoded = read_image(path.string());
  std::filesystem::remove(path);
  StillSettings s = request(40, 30, 4).settings;
  s.threads = 2;
  Image expected = render_still(*scene(), scene()->camera, s).image;
  ASSERT_EQ(decoded.width, 40);
  ASSERT_EQ(decoded.height, 30);
  ImageDifference d = compare_images(decoded, expected, 0.5);
  EXPECT_EQ(d.fraction_over, 0.0) << d.to_string() << " (8-bit rounding only: every pixel within half a step)";
}

TEST(StillRenderer, CancelledStillsAreDroppedAndTheQueueIsBounded) {
  Posted owner;
  int finished = 0;
  std::vector<std::shared_ptr<StillProgress>> accepted;
  {
    StillRenderer stills(owner.post(), 1);
    int refused = 0;
    // A long still first: while it renders (or waits) at most one more fits.
    for (int i = 0; i < 3; ++i) {
      auto p = stills.submit(request(512, 512, 64), [&](StillRenderer::Result) { ++finished; });
      if (p) accepted.push_back(p);
      else ++refused;
    }
    EXPECT_GE(refused, 1) << "one renders and at most one waits";
    EXPECT_LE(accepted.size(), 2u);
    for (auto& p : accepted) p->cancel = true;
    // Cancelled stills give their places back: a new one is taken at once.
    auto again = stills.submit(request(16, 16, 1), [&](StillRenderer::Result) {});
    ASSERT_TRUE(again);
    again->cancel = true;
    // The destructor does not wait for the cancelled stills to finish rendering.
  }
  EXPECT_TRUE(owner.jobs.empty()) << "a cancelled still is never handed back";
  EXPECT_EQ(finished, 0);
  for (auto& p : accepted) EXPECT_LT(p->rows_done.load(), 512) << "it stopped early";
}

}  // namespace
}  // namespace frameless::net
