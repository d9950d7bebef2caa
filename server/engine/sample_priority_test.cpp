#include "engine/sample_priority.h"

#include <gtest/gtest.h>

#include <chrono>
#include <set>
#include <thread>

#include "engine/engine.h"
#include "engine/view.h"
#include "engine/test_scenes.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless::engine {
namespace {

TEST(SamplePriority, AChangeIsAnotherObjectOrAChannelMovingMoreThanAVisibleStep) {
  const uint32_t grey = 0xff808080u;
  EXPECT_FALSE(SamplePriority::changed(grey, 3, grey, 3));
  EXPECT_TRUE(SamplePriority::changed(grey, 3, grey, 4)) << "another object, the same colour";
  for (int shift : {0, 8, 16}) {
    const uint32_t step = uint32_t(SamplePriority::kVisibleStep) << shift;
    EXPECT_FALSE(SamplePriority::changed(grey, 3, grey + step, 3)) << "channel at bit " << shift << ", +" << SamplePriority::kVisibleStep;
    EXPECT_FALSE(SamplePriority::changed(grey, 3, grey - step, 3)) << "channel at bit " << shift << ", -" << SamplePriority::kVisibleStep;
    EXPECT_TRUE(SamplePriority::changed(grey, 3, grey + step + (1u << shift), 3)) << "channel at bit " << shift;
    EXPECT_TRUE(SamplePriority::changed(grey, 3, grey - step - (1u << shift), 3)) << "channel at bit " << shift;
  }
  EXPECT_FALSE(SamplePriority::changed(grey, 3, grey & 0x00ffffffu, 3)) << "alpha is no colour";
}

TEST(SamplePriority, AMarkHeatsThePixelAndItsNeighboursAndUnchangedSamplesCoolThem) {
  const int w = 5, h = 4;
  SamplePriority priority(w, h);
  auto hot_set = [&] {
    std::set<uint32_t> hot;
    for (uint32_t p = 0; p < uint32_t(w * h); ++p)
      if (priority.hot(p)) hot.insert(p);
    return hot;
  };
  EXPECT_TRUE(hot_set().empty());
  priority.mark(0);  // a corner: itself and three neighbours
  EXPECT_EQ(hot_set(), (std::set<uint32_t>{0, 1, 5, 6}));
  priority.mark(2 * w + 2);  // inside: the 3x3 block around (2, 2)
  EXPECT_EQ(hot_set(), (std::set<uint32_t>{0, 1, 5, 6, 7, 8, 11, 12, 13, 16, 17, 18}));
  for (int k = 0; k < SamplePriority::kHeat; ++k) {
    EXPECT_TRUE(priority.hot(0)) << "after " << k << " unchanged samples";
    priority.cool(0);
  }
  EXPECT_FALSE(priority.hot(0)) << "cool after kHeat unchanged samples";
  priority.cool(0);
  EXPECT_FALSE(priority.hot(0)) << "cooling a cold pixel leaves it cold";
  priority.clear();
  EXPECT_TRUE(hot_set().empty());
}

std::shared_ptr<const Scene> ball_scene() { return bouncing_ball_scene(); }

ViewConfig ball_config(int w, int h) {
  ViewConfig c;
  c.mode = Mode::frameless;
  c.width = w;
  c.height = h;
  c.settings.camera_pickup_fraction = 1.0f;  // a quantum of a whole pass
  c.settings.reproject = false;
  c.camera = {ball_scene()->camera, 0};
  return c;
}

// Every pixel's trace count, row-major.
std::vector<uint32_t> traces(const View& view, int threads, int w, int h) {
  std::vector<uint32_t> t(size_t(w) * size_t(h), 0);
  for (int k = 0; k < threads; ++k)
    for (size_t i = 0; i < view.pixel_state(k).size(); ++i) t[view.pixel_indices(k)[i]] = view.pixel_state(k)[i].traces;
  return t;
}

// One whole pass of every thread (and whatever each traces beside it).
void one_pass(View& view, int threads) {
  for (int t = 0; t < threads; ++t) ASSERT_EQ(view.render_quantum(t, uint32_t(view.thread_pixel_count(t))), view.thread_pixel_count(t));
}

TEST(Frameless, PixelsAMovingObjectChangesAreTracedAgainAndNoOthers) {
  const int w = 48, h = 40, threads = 2, passes = 8;
  const float T = ball_scene()->dynamic.spheres()[0].period();
  View view(ball_scene(), ball_config(w, h), threads);
  view.pin_scene_time(0.0f);
  one_pass(view, threads);  // the first samples, then one with the camera standing
  one_pass(view, threads);
  EXPECT_EQ(view.stats().prioritized, 0u) << "nothing changed yet";
  const std::vector<uint32_t> before = traces(view, threads, w, h);
  std::vector<uint32_t> image = view.read_image();
  std::vector<bool> near_change(size_t(w * h), false);  // changed in some pass, or next to a pixel that did
  for (int k = 1; k <= passes; ++k) {
    view.pin_scene_time(float(k) * T / 16);  // the ball falls
    one_pass(view, threads);
    const std::vector<uint32_t> now = view.read_image();
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (SamplePriority::changed(image[size_t(y * w + x)], 0, now[size_t(y * w + x)], 0) == false) continue;
        for (int yy = std::max(0, y - 1); yy <= std::min(h - 1, y + 1); ++yy)
          for (int xx = std::max(0, x - 1); xx <= std::min(w - 1, x + 1); ++xx) near_change[size_t(yy * w + xx)] = true;
      }
    image = now;
  }
  const std::vector<uint32_t> after = traces(view, threads, w, h);
  uint64_t extra = 0;
  size_t changing = 0;
  for (size_t p = 0; p < after.size(); ++p) {
    const uint32_t n = after[p] - before[p];
    ASSERT_GE(n, uint32_t(passes)) << "pixel " << p << ": the pass reaches every pixel";
    if (!near_change[p]) {
      ASSERT_EQ(n, uint32_t(passes)) << "pixel " << p << " never changed, nor a neighbour, yet was traced again";
    }
    extra += n - passes;
    changing += near_change[p];
  }
  EXPECT_GT(changing, size_t(w * h / 50)) << "the ball moved across the picture";
  EXPECT_GE(extra, changing / 2) << "pixels the ball changed are traced again";
  EXPECT_EQ(view.stats().prioritized, extra) << "stats count exactly the extra traces";
  // And the picture is still exactly the still image at the pinned time.
  StillSettings settings{.width = w, .height = h, .threads = 1};
  settings.state.time = float(passes) * T / 16;
  Image still = render_still(*ball_scene(), ball_scene()->camera, settings).image;
  for (size_t p = 0; p < image.size(); ++p) ASSERT_EQ(image[p], pack_rgba8(still.pixels[p])) << "pixel " << p;
}

TEST(Frameless, NoPixelIsTracedAgainWhileTheCameraMoves) {
  const int w = 48, h = 40, threads = 2;
  const float T = ball_scene()->dynamic.spheres()[0].period();
  View view(ball_scene(), ball_config(w, h), threads);
  one_pass(view, threads);
  CameraSpec camera = ball_scene()->camera;
  for (int k = 1; k <= 6; ++k) {
    view.pin_scene_time(float(k) * T / 16);
    camera.eye.x += 0.05f;  // a new camera every pass
    view.set_camera({camera, uint32_t(k)});
    one_pass(view, threads);
  }
  EXPECT_EQ(view.stats().prioritized, 0u) << "while the camera moves the pass has all the time";
  // Once it stood for a whole pass, the ball's pixels are traced again.
  one_pass(view, threads);
  for (int k = 7; k <= 10 && view.stats().prioritized == 0; ++k) {
    view.pin_scene_time(float(k) * T / 16);
    one_pass(view, threads);
  }
  EXPECT_GT(view.stats().prioritized, 0u);
}

TEST(Frameless, PrioritySamplingOnEveryRenderThreadIsRaceFree) {
  // Threads mark each other's pixels while they trace a ball in motion (run under TSan).
  Engine engine(2);
  auto view = engine.create_view(ball_scene(), ball_config(64, 48));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (view->stats().prioritized < 20000 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_GE(view->stats().prioritized, 20000u) << "hot pixels of the moving ball are traced again";
}

TEST(Frameless, AStaticSceneIsNeverTracedAgainBesideItsPass) {
  // Blending and jitter change pixels under a still camera too; the pass paces convergence.
  const int w = 40, h = 30, threads = 2;
  ViewConfig c;
  c.mode = Mode::frameless;
  c.width = w;
  c.height = h;
  c.settings.camera_pickup_fraction = 1.0f;
  c.settings.jitter = true;
  c.settings.blend_alpha = 0.5f;
  c.camera = {shared_builtin_scene()->camera, 0};
  View view(shared_builtin_scene(), c, threads);
  for (int k = 0; k < 4; ++k)
    for (int t = 0; t < threads; ++t) view.render_quantum(t, uint32_t(view.thread_pixel_count(t)));
  EXPECT_EQ(view.stats().prioritized, 0u);
}

}  // namespace
}  // namespace frameless::engine
