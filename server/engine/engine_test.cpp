#include "engine/engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstring>
#include <thread>

#include "engine/test_scenes.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless::engine {
namespace {

using namespace std::chrono_literals;

std::shared_ptr<const Scene> default_scene() { return shared_builtin_scene(); }

std::shared_ptr<const Scene> bouncing_scene() { return bouncing_ball_scene(); }

ViewConfig config(Mode mode, int w, int h, ViewSettings settings = {}) {
  ViewConfig c;
  c.mode = mode;
  c.width = w;
  c.height = h;
  c.settings = settings;
  c.camera = {default_scene()->camera, 0};
  return c;
}

// Waits until every render thread of the engine sleeps (its Views have converged).
bool wait_for_rest(const Engine& engine, std::chrono::seconds limit = 60s) {
  auto deadline = std::chrono::steady_clock::now() + limit;
  while (engine.resting_threads() != engine.threads())
    if (std::chrono::steady_clock::now() > deadline) return false;
    else std::this_thread::sleep_for(1ms);
  return true;
}

// Waits until every chunk of the View has been updated at least `passes` times.
bool wait_for_passes(const View& view, uint64_t passes, std::chrono::seconds limit = 60s) {
  auto deadline = std::chrono::steady_clock::now() + limit;
  while (std::chrono::steady_clock::now() < deadline) {
    bool all = true;
    for (uint32_t c = 0; c < view.layout().chunks.size() && all; ++c) all = view.chunk_version(c) >= passes;
    if (all) return true;
    std::this_thread::sleep_for(2ms);
  }
  return false;
}

std::vector<uint32_t> still_rgba(const CameraSpec& camera, int w, int h) {
  return engine::still_rgba(*default_scene(), camera, w, h);
}

TEST(Engine, FramelessPassesOfAStillCameraEqualTheStillImage) {
  const int w = 97, h = 61;  // odd sizes: the generalized curve and partial chunks
  Engine engine(2);
  auto view = engine.create_view(default_scene(), config(Mode::frameless, w, h));
  ASSERT_TRUE(wait_for_rest(engine));
  EXPECT_EQ(view->stats().pixels, uint64_t(w * h)) << "one pass, then rest: nothing can change any more";
  engine.pause();
  std::vector<uint32_t> want = still_rgba(default_scene()->camera, w, h);
  EXPECT_EQ(count_differences(view->read_image(), want), 0u) << "pixels differing from the still image";
  // The float state matches too, not only its 8-bit image.
  Image still = render_still(*default_scene(), default_scene()->camera, {.width = w, .height = h, .threads = 1}).image;
  for (int t = 0; t < engine.threads(); ++t) {
    const auto& state = view->pixel_state(t);
    const auto& index = view->pixel_indices(t);
    for (size_t i = 0; i < state.size(); ++i) ASSERT_EQ(state[i].mean, still.pixels[index[i]]) << "pixel " << index[i];
  }
  engine.resume();
}

TEST(Engine, SyncFramesEqualTheStillImage) {
  const int w = 131, h = 67;  // partial tiles at the right and bottom
  Engine engine(2);
  auto view = engine.create_view(default_scene(), config(Mode::sync, w, h));
  ASSERT_TRUE(wait_for_rest(engine));
  EXPECT_EQ(view->stats().frames, 1u) << "a second frame of the same camera would be the first again";
  EXPECT_EQ(count_differences(view->read_image(), still_rgba(default_scene()->camera, w, h)), 0u);
  EXPECT_EQ(view->stats().pixels, uint64_t(w * h));
}

TEST(Engine, DynamicObjectsMoveBetweenFramesWithoutTouchingTheStaticBvh) {
  const int w = 48, h = 40;
  auto scene = bouncing_scene();
  const RTCScene bvh = scene->rtc();
  RTCBounds before;
  rtcGetSceneBounds(bvh, &before);
  const float T = scene->dynamic.spheres()[0].period();
  for (Mode mode : {Mode::sync, Mode::frameless}) {
    Engine engine(2);
    ViewConfig c;
    c.mode = mode;
    c.width = w;
    c.height = h;
    c.camera = {scene->camera, 0};
    auto view = engine.create_view(scene, c);
    std::vector<uint32_t> seen[2];
    for (int k = 0; k < 2; ++k) {
      const float time = k == 0 ? 0.0f : T / 2;  // at the top, then on the floor
      view->pin_scene_time(time);
      // Two whole updates after the pin: everything shown is traced at the pinned time.
      if (mode == Mode::sync) {
        uint64_t frames = view->frames_completed();
        auto deadline = std::chrono::steady_clock::now() + 60s;
        while (view->frames_completed() < frames + 2 && std::chrono::steady_clock::now() < deadline)
          std::this_thread::sleep_for(1ms);
      } else {
        // Chunk versions count quanta that touched a chunk, not passes: wait until every thread
        // finished the quantum in flight at the pin (at most kQuantumPixels) and then a whole
        // pass of its pixels (hot pixels traced again besides do not count).
        auto pass_pixels = [&] {
          ViewStats s = view->stats();
          for (size_t t = 0; t < s.thread_pixels.size(); ++t) s.thread_pixels[t] -= s.thread_prioritized[t];
          return s.thread_pixels;
        };
        const std::vector<uint64_t> before = pass_pixels();
        auto done = [&] {
          const std::vector<uint64_t> now = pass_pixels();
          for (int t = 0; t < engine.threads(); ++t)
            if (now[size_t(t)] - before[size_t(t)] < view->thread_pixel_count(t) + Engine::kQuantumPixels) return false;
          return true;
        };
        auto deadline = std::chrono::steady_clock::now() + 60s;
        while (!done() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(1ms);
        ASSERT_TRUE(done());
      }
      engine.pause();
      seen[k] = view->read_image();
      engine.resume();
      StillSettings settings{.width = w, .height = h, .threads = 1};
      settings.state.time = time;
      Image still = render_still(*scene, scene->camera, settings).image;
      std::vector<uint32_t> want(still.pixels.size());
      for (size_t i = 0; i < want.size(); ++i) want[i] = pack_rgba8(still.pixels[i]);
      EXPECT_EQ(count_differences(seen[k], want), 0u) << to_string(mode) << ": the still image at time " << time;
    }
    EXPECT_GT(count_differences(seen[0], seen[1]), size_t(w * h / 50)) << to_string(mode) << ": the ball moved";
  }
  RTCBounds after;
  rtcGetSceneBounds(bvh, &after);
  EXPECT_EQ(scene->rtc(), bvh);
  EXPECT_EQ(std::memcmp(&before, &after, sizeof before), 0) << "the static BVH is the same";
}

TEST(Engine, ViewsComeAndGoWhileRendering) {
  Engine engine(2);
  // A moving scene: Views never converge, so they render all along.
  ViewConfig ca = config(Mode::frameless, 64, 48), cb = config(Mode::sync, 64, 48);
  ca.camera = cb.camera = {bouncing_scene()->camera, 0};
  auto a = engine.create_view(bouncing_scene(), ca);
  auto b = engine.create_view(bouncing_scene(), cb);
  ASSERT_TRUE(wait_for_passes(*a, 1));
  ASSERT_TRUE(wait_for_passes(*b, 1));
  // Both Views progress: the pool shares its threads.
  uint64_t a0 = a->stats().pixels, b0 = b->stats().pixels;
  std::this_thread::sleep_for(100ms);
  EXPECT_GT(a->stats().pixels, a0);
  EXPECT_GT(b->stats().pixels, b0);
  engine.remove_view(a);
  uint64_t a1 = a->stats().pixels;
  std::this_thread::sleep_for(50ms);
  EXPECT_EQ(a->stats().pixels, a1) << "a removed View is not rendered any more";
  // Camera and settings change while rendering.
  CameraState moved{bouncing_scene()->camera, 7};
  moved.spec.eye.x += 0.5f;
  b->set_camera(moved);
  ViewSettings s = b->settings();
  s.shading = Shading::eyelight;
  b->set_settings(s);
  auto deadline = std::chrono::steady_clock::now() + 30s;
  while (b->chunk_camera_sequence(0) != 7 && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(1ms);
  EXPECT_EQ(b->chunk_camera_sequence(0), 7u);
  engine.remove_view(b);
  EXPECT_EQ(engine.view_count(), 0u);
  auto c = engine.create_view(default_scene(), config(Mode::frameless, 32, 32));
  EXPECT_TRUE(wait_for_passes(*c, 1)) << "threads wake for a View added after the list was empty";
}

TEST(Engine, FairShareBetweenTwoFramelessViews) {
  Engine engine(2);
  ViewConfig c = config(Mode::frameless, 160, 120);
  c.camera = {bouncing_scene()->camera, 0};  // a moving scene: never converged, always rendering
  auto a = engine.create_view(bouncing_scene(), c);
  auto b = engine.create_view(bouncing_scene(), c);
  // Compare what each got over the same window, once both exist and render: a window of work
  // (twenty passes' worth of pixels between them), not of time, so a loaded machine (or a
  // sanitizer's) measures the same thing, only slower.
  const auto deadline = std::chrono::steady_clock::now() + 60s;
  auto wait_until = [&](auto done) {
    while (!done() && std::chrono::steady_clock::now() < deadline) std::this_thread::sleep_for(1ms);
  };
  wait_until([&] { return a->stats().pixels > 0 && b->stats().pixels > 0; });
  const uint64_t a0 = a->stats().pixels, b0 = b->stats().pixels;
  const uint64_t window = 20 * 160 * 120;
  wait_until([&] { return a->stats().pixels - a0 + b->stats().pixels - b0 >= window; });
  engine.pause();
  double pa = double(a->stats().pixels - a0), pb = double(b->stats().pixels - b0);
  EXPECT_GE(pa + pb, double(window)) << "the window's work was done before the deadline";
  EXPECT_NEAR(pa / (pa + pb), 0.5, 0.12) << pa << " vs " << pb;
  engine.resume();
}

// Runs one full pass of every thread's pixels on the calling thread, no Engine threads.
void render_passes(View& view, int threads, int passes) {
  for (int p = 0; p < passes; ++p)
    for (int t = 0; t < threads; ++t) {
      uint64_t left = view.thread_pixel_count(t);
      while (left > 0) {
        uint64_t done = view.render_quantum(t, uint32_t(left));
        if (done == 0) return;  // converged: this thread rests
        left -= done;
      }
    }
}

TEST(Frameless, BlendingConvergesAtTheRateAlphaPredicts) {
  const int w = 40, h = 30, threads = 2;
  ViewSettings replace;
  replace.camera_pickup_fraction = 1.0f;
  View view(default_scene(), config(Mode::frameless, w, h, replace), threads);
  render_passes(view, threads, 1);
  std::vector<std::vector<PixelState>> before = {view.pixel_state(0), view.pixel_state(1)};

  // Another shading of the same surfaces: every pixel keeps its history and blends towards it.
  ViewSettings blend = replace;
  blend.blend_alpha = 0.3f;
  blend.shading = Shading::eyelight;
  view.set_settings(blend);
  const int k = 5;
  render_passes(view, threads, k);
  StillSettings still{.width = w, .height = h, .threads = 1, .shading = Shading::eyelight};
  Image target = render_still(*default_scene(), default_scene()->camera, still).image;
  const float keep = std::pow(1.0f - blend.blend_alpha, float(k));
  for (int t = 0; t < threads; ++t) {
    for (size_t i = 0; i < view.pixel_state(t).size(); ++i) {
      glm::vec3 want = target.pixels[view.pixel_indices(t)[i]] + keep * (before[size_t(t)][i].mean -
                                                                         target.pixels[view.pixel_indices(t)[i]]);
      glm::vec3 got = view.pixel_state(t)[i].mean;
      for (int c = 0; c < 3; ++c) ASSERT_NEAR(got[c], want[c], 1e-5f) << "pixel " << view.pixel_indices(t)[i];
      EXPECT_EQ(view.pixel_state(t)[i].visits, uint32_t(k + 1));
    }
  }
}

TEST(Frameless, HistoryStartsOverWhereThePixelShowsAnotherSurface) {
  const int w = 40, h = 30, threads = 2;
  ViewSettings settings;
  settings.camera_pickup_fraction = 1.0f;
  settings.blend_alpha = 0.25f;
  settings.reproject = false;
  View view(default_scene(), config(Mode::frameless, w, h, settings), threads);
  render_passes(view, threads, 3);
  CameraSpec other = default_scene()->camera;
  other.eye = {1.5f, 2.0f, 5.0f};
  view.set_camera({other, 1});
  render_passes(view, threads, 1);
  Image target = render_still(*default_scene(), other, {.width = w, .height = h, .threads = 1}).image;
  size_t restarted = 0, total = 0;
  for (int t = 0; t < threads; ++t)
    for (size_t i = 0; i < view.pixel_state(t).size(); ++i, ++total) {
      const PixelState& ps = view.pixel_state(t)[i];
      if (ps.visits != 1) continue;
      ++restarted;
      // No trace of the old view: exactly the new sample, where blending would keep 75% of the old.
      ASSERT_EQ(ps.mean, target.pixels[view.pixel_indices(t)[i]]) << "pixel " << view.pixel_indices(t)[i];
    }
  EXPECT_GT(restarted, total * 9 / 10) << "the camera moved: nearly every pixel shows another point";
  // A still camera keeps history: two more passes add two visits to every pixel.
  std::vector<std::vector<PixelState>> before = {view.pixel_state(0), view.pixel_state(1)};
  render_passes(view, threads, 2);
  for (int t = 0; t < threads; ++t)
    for (size_t i = 0; i < view.pixel_state(t).size(); ++i)
      ASSERT_EQ(view.pixel_state(t)[i].visits, before[size_t(t)][i].visits + 2) << "pixel " << view.pixel_indices(t)[i];
}

TEST(Frameless, JitterConvergesToTheSupersampledImage) {
  const int w = 40, h = 30, threads = 2;
  const Scene& scene = *default_scene();
  // The reference: the mean of the four jitter positions of every pixel.
  Camera camera(scene.camera, w, h);
  WhittedTracer tracer(scene);
  PacketTracer packets(scene, tracer);
  std::vector<glm::vec3> want(size_t(w * h));
  for (int i = 0; i < w * h; ++i) {
    Ray rays[4];
    PrimarySample s[4];
    SampleContext counts;
    for (int j = 0; j < 4; ++j)
      rays[j] = camera.ray(float(i % w) + kJitterPositions[j][0], float(i / w) + kJitterPositions[j][1]);
    packets.trace(rays, 4, Shading::full, s, counts);
    want[size_t(i)] = (s[0].color + s[1].color + s[2].color + s[3].color) * 0.25f;
  }
  for (float alpha : {1.0f, 0.5f}) {
    ViewSettings settings;
    settings.jitter = true;
    settings.blend_alpha = alpha;
    settings.camera_pickup_fraction = 1.0f;
    View view(default_scene(), config(Mode::frameless, w, h, settings), threads);
    const int passes = alpha == 1.0f ? 2 : 30;
    render_passes(view, threads, passes);
    double worst = 0.0;
    for (int t = 0; t < threads; ++t)
      for (size_t i = 0; i < view.pixel_state(t).size(); ++i)
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, double(std::abs(view.pixel_state(t)[i].mean[c] - want[view.pixel_indices(t)[i]][c])));
    EXPECT_LT(worst, alpha == 1.0f ? 1e-5 : 1e-3) << "alpha " << alpha << " after " << passes << " passes";
  }
}

TEST(Frameless, StochasticSoftShadowsConvergeThroughBlending) {
  const int w = 40, h = 30, threads = 2;
  nlohmann::json doc = nlohmann::json::parse(kBuiltinSceneJson);
  doc["shadows"] = {{"method", "stochastic"}};
  doc["lights"][0]["radius"] = 2.5;  // wide penumbrae
  auto scene = std::make_shared<const Scene>(load_scene_json(doc, "stochastic default", "."));
  // The reference: each pixel centre's shadows averaged over 512 random light points.
  Camera camera(scene->camera, w, h);
  WhittedTracer tracer(*scene);
  PacketTracer packets(*scene, tracer);
  std::vector<glm::vec3> want(size_t(w * h), glm::vec3(0.0f));
  for (int i = 0; i < w * h; ++i) {
    Ray ray = camera.ray(float(i % w) + 0.5f, float(i / w) + 0.5f);
    SampleContext context;
    for (int k = 0; k < 512; ++k) {
      context.random.reseed(uint64_t(i) + 1000000, uint64_t(k));
      PrimarySample s;
      packets.trace(&ray, 1, Shading::full, &s, context);
      want[size_t(i)] += s.color / 512.0f;
    }
  }
  auto error_after = [&](float alpha, int passes) {
    ViewSettings settings;
    settings.blend_alpha = alpha;
    settings.camera_pickup_fraction = 1.0f;
    ViewConfig c = config(Mode::frameless, w, h, settings);
    c.camera = {scene->camera, 0};
    View view(scene, c, threads);
    render_passes(view, threads, passes);
    double sum = 0;
    for (int t = 0; t < threads; ++t)
      for (size_t i = 0; i < view.pixel_state(t).size(); ++i)
        for (int k = 0; k < 3; ++k) sum += std::abs(view.pixel_state(t)[i].mean[k] - want[view.pixel_indices(t)[i]][k]);
    return sum / double(3 * w * h);
  };
  const double one_sample = error_after(1.0f, 3), blended = error_after(0.05f, 150);
  std::cout << "[ stochastic ] mean error: one sample " << one_sample << ", blended " << blended << "\n";
  EXPECT_GT(one_sample, 0.001) << "a single sample per pixel should be visibly noisy in the penumbrae";
  EXPECT_LT(blended, 0.35 * one_sample) << "one sample " << one_sample << ", blended " << blended;
}

TEST(Frameless, PerPixelStateRecordsDepthObjectAndTime) {
  View view(default_scene(), config(Mode::frameless, 32, 24), 1);
  render_passes(view, 1, 1);
  size_t hits = 0, misses = 0;
  for (const PixelState& s : view.pixel_state(0)) {
    EXPECT_EQ(s.visits, 1u);
    EXPECT_GE(s.last_update, 0.0f);
    if (s.object == UINT32_MAX) {
      ++misses;
      EXPECT_EQ(s.depth, HUGE_VALF);
    } else {
      ++hits;
      EXPECT_GT(s.depth, 0.0f);
      EXPECT_LT(s.object, default_scene()->object_count());
    }
  }
  EXPECT_GT(hits, 0u);
  EXPECT_GT(misses, 0u);
}

TEST(Frameless, ChunkVersionsTellWhatChanged) {
  View view(default_scene(), config(Mode::frameless, 64, 64), 2);
  for (uint32_t c = 0; c < view.layout().chunks.size(); ++c) EXPECT_EQ(view.chunk_version(c), 0u);
  // One small quantum of thread 0 touches only some of its chunks.
  view.render_quantum(0, 64);
  std::vector<ThreadChunks> parts = partition_chunks(view.layout(), 2, 1);
  size_t changed = 0;
  for (uint32_t c = 0; c < view.layout().chunks.size(); ++c) {
    if (view.chunk_version(c) == 0) continue;
    ++changed;
    EXPECT_EQ(c % 2, 0u) << "only thread 0's chunks changed";
  }
  EXPECT_EQ(changed, 1u) << "64 pixels lie in the first chunk of its permutation";
  EXPECT_EQ(view.chunk_version(parts[0].chunks[0]), 1u);
}

}  // namespace
}  // namespace frameless::engine

namespace frameless::engine {
namespace {

// The chunks one thread's passes visit, in order, each pass as a list: a 64x64 View (16 whole
// 16x16 chunks) rendered by hand one chunk a quantum (no Engine), the order read off the versions.
std::vector<std::vector<uint32_t>> visit_orders(bool reshuffle, int passes) {
  ViewConfig c = config(Mode::frameless, 64, 64);
  c.rest_when_converged = false;
  c.reshuffle_each_pass = reshuffle;
  c.settings.camera_pickup_fraction = 1.0f;
  View view(default_scene(), c, 1);
  const uint32_t chunks = uint32_t(view.layout().chunks.size());
  std::vector<std::vector<uint32_t>> orders(static_cast<size_t>(passes));
  for (auto& order : orders)
    for (uint32_t q = 0; q < chunks; ++q) {
      std::vector<uint64_t> before(chunks);
      for (uint32_t k = 0; k < chunks; ++k) before[k] = view.chunk_version(k);
      view.render_quantum(0, 256);  // exactly one chunk
      for (uint32_t k = 0; k < chunks; ++k)
        if (view.chunk_version(k) != before[k]) order.push_back(k);
    }
  return orders;
}

TEST(Frameless, ChunksMayBeVisitedInAFreshRandomOrderEveryPass) {
  const auto fixed = visit_orders(false, 3);
  const auto fresh = visit_orders(true, 3);
  for (const auto& orders : {fixed, fresh})
    for (const auto& order : orders) {
      std::vector<uint32_t> sorted = order;
      std::sort(sorted.begin(), sorted.end());
      ASSERT_EQ(std::adjacent_find(sorted.begin(), sorted.end()), sorted.end()) << "a chunk twice in one pass";
      ASSERT_EQ(sorted.size(), 16u) << "every chunk once a pass, one a quantum";
    }
  EXPECT_EQ(fixed[0], fixed[1]) << "one permutation forever (the paper's)";
  EXPECT_EQ(fixed[1], fixed[2]);
  EXPECT_EQ(fresh[0], fixed[0]) << "the first pass is the static permutation";
  EXPECT_NE(fresh[1], fresh[0]) << "a fresh order the next pass";
  EXPECT_NE(fresh[2], fresh[1]);
}

}  // namespace
}  // namespace frameless::engine

namespace frameless::engine {
namespace {

// Renders the View by hand (one thread, no Engine) until it rests; false after `limit` quanta.
bool render_until_rest(View& view, int limit = 100000) {
  for (int i = 0; i < limit; ++i)
    if (view.render_quantum(0, 256) == 0 && view.resting(0)) return true;
  return false;
}

TEST(Frameless, CoarsePassesWhileTheCameraMovesThenEveryPixelRefinedBeforeRest) {
  const int w = 63, h = 47;  // odd: blocks cut at the right and bottom edges
  ViewConfig c = config(Mode::frameless, w, h);
  c.coarse_while_moving = true;
  c.settings.reproject = false;
  View view(default_scene(), c, 1);
  CameraSpec moved = default_scene()->camera;
  moved.eye.x += 0.3f;
  view.set_camera({moved, 1});
  // A coarse pass: a quarter of the pixels traced, each shown on its 2x2 block.
  uint64_t traced = 0;
  while (traced < uint64_t((w + 1) / 2) * uint64_t((h + 1) / 2)) traced += view.render_quantum(0, 64);
  EXPECT_EQ(view.stats().pixels, traced);
  const std::vector<uint32_t> image = view.read_image();
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      ASSERT_EQ(image[size_t(y * w + x)], image[size_t((y & ~1) * w + (x & ~1))]) << x << "," << y;
  // The camera now stands: it refines every pixel before it rests, to the still image exactly.
  ASSERT_TRUE(render_until_rest(view));
  EXPECT_EQ(count_differences(view.read_image(), still_rgba(moved, w, h)), 0u);
}

TEST(Frameless, AFreshOrderEveryPassStillRestsOnlyOnceEveryPixelShowsTheNewCamera) {
  const int w = 64, h = 64;
  ViewConfig c = config(Mode::frameless, w, h);
  c.reshuffle_each_pass = true;
  c.settings.reproject = false;
  View view(default_scene(), c, 1);
  ASSERT_TRUE(render_until_rest(view));
  CameraSpec moved = default_scene()->camera;
  for (int change = 1; change <= 6; change += 2) {
    // A camera change in the middle of a pass (5 of its 16 chunks done with the camera before):
    // the rest of that pass, then a pass in a new order, before every chunk shows this camera.
    moved.eye.x += 0.2f;
    view.set_camera({moved, uint32_t(change)});
    for (int q = 0; q < 5; ++q) view.render_quantum(0, 256);
    moved.eye.y += 0.1f;
    view.set_camera({moved, uint32_t(change + 1)});
    ASSERT_TRUE(render_until_rest(view));
    EXPECT_EQ(count_differences(view.read_image(), still_rgba(moved, w, h)), 0u) << "change " << change;
  }
}

}  // namespace
}  // namespace frameless::engine

namespace frameless::engine {
namespace {

TEST(Frameless, AtRestEveryChunkSaysItShowsTheCurrentCamera) {
  View view(default_scene(), config(Mode::frameless, 64, 64), 1);
  ASSERT_TRUE(render_until_rest(view));
  CameraSpec moved = default_scene()->camera;
  moved.eye.x += 0.2f;
  view.set_camera({moved, 1});
  view.render_quantum(0, 100);  // into the middle of a chunk
  moved.eye.y += 0.1f;
  view.set_camera({moved, 2});  // the pass goes on from there with camera 2, and ends there
  ASSERT_TRUE(render_until_rest(view));
  for (uint32_t c = 0; c < view.layout().chunks.size(); ++c) {
    EXPECT_EQ(view.framebuffer().chunk_oldest_camera(c), 2u) << "chunk " << c;
    EXPECT_EQ(view.framebuffer().chunk_newest_camera(c), 2u) << "chunk " << c;
  }
  EXPECT_EQ(count_differences(view.read_image(), still_rgba(moved, 64, 64)), 0u);
}

}  // namespace
}  // namespace frameless::engine
