#include "engine/reprojection.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <thread>

#include <glm/trigonometric.hpp>

#include "engine/engine.h"
#include "engine/test_scenes.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless::engine {
namespace {

using namespace std::chrono_literals;

// A textured plane under a point light, no shadows to cast: a diffuse surface looks the same
// from anywhere, so a camera translation moves its picture and changes nothing else.
std::shared_ptr<const Scene> marble_plane() {
  static std::shared_ptr<const Scene> scene = std::make_shared<Scene>(load_scene_json(nlohmann::json::parse(R"({
    "camera": {"eye": [0, 5, 2.5], "look_at": [0, 0, 0], "fov": 45},
    "ambient": {"type": "constant", "color": [0.2, 0.2, 0.2]},
    "background": [0.1, 0.2, 0.4],
    "lights": [{"type": "point", "position": [0, 50, 0]}],
    "textures": {"marble": {"type": "marble", "colors": [[0.9, 0.9, 0.85], [0.2, 0.25, 0.3]], "scale": 0.4,
                             "frequency": 0.25}},
    "materials": {"floor": {"type": "diffuse", "texture": "marble"}},
    "objects": [{"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "size": 200, "material": "floor"}]})"),
                                                                                        "marble plane", "."));
  return scene;
}

double mean_abs_difference(uint32_t a, uint32_t b) {
  double d = 0;
  for (int c = 0; c < 3; ++c) d += std::abs(int((a >> (8 * c)) & 255) - int((b >> (8 * c)) & 255));
  return d / 3.0;
}

void render_pass(View& view, int threads) {
  for (int t = 0; t < threads; ++t) {
    uint64_t left = view.thread_pixel_count(t);
    while (left > 0) {
      uint64_t done = view.render_quantum(t, uint32_t(left));
      if (done == 0) break;
      left -= done;
    }
  }
}

struct WarpErrors {
  double warped = 0, stale = 0;  // mean 8-bit error away from the uncovered edge
  uint64_t reprojected = 0;
};

// Renders `from`, moves to `to`, runs the one quantum that warps (and traces 64 pixels), and
// compares with the still image of `to` away from the right and bottom `edge` pixels.
WarpErrors warp_errors(const CameraSpec& from, const CameraSpec& to, int w, int h, int edge) {
  auto scene = marble_plane();
  ViewConfig c;
  c.width = w, c.height = h;
  c.camera = {from, 0};
  c.settings.camera_pickup_fraction = 1.0f;
  View view(scene, c, 1);
  render_pass(view, 1);
  const std::vector<uint32_t> before = view.read_image();
  view.set_camera({to, 1});
  EXPECT_EQ(view.render_quantum(0, 64), 64u);
  const std::vector<uint32_t> warped = view.read_image();
  const std::vector<uint32_t> want = still_rgba(*scene, to, w, h);
  WarpErrors e;
  e.reprojected = view.stats().reprojected;
  size_t n = 0;
  for (int y = 0; y < h - edge; ++y)
    for (int x = 0; x < w - edge; ++x, ++n) {
      const size_t i = size_t(y * w + x);
      e.warped += mean_abs_difference(warped[i], want[i]);
      e.stale += mean_abs_difference(before[i], want[i]);
    }
  e.warped /= double(n), e.stale /= double(n);
  return e;
}

TEST(Reprojection, AWholePixelTranslationOverAPlaneIsExact) {
  // Straight down at the plane, then 3 pixels' width to the side: every sample lands on a pixel
  // centre of the new view, so the warp is the new still image but for the 3 uncovered columns.
  const int w = 96, h = 64;
  CameraSpec down{{0.0f, 5.0f, 0.0f}, {0.0f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}, 45.0f};
  const float pixel = 2.0f * 5.0f * std::tan(glm::radians(22.5f)) / float(h);
  CameraSpec moved = down;
  moved.eye.x += 3.0f * pixel;
  moved.look_at.x += 3.0f * pixel;
  WarpErrors e = warp_errors(down, moved, w, h, 4);
  std::cout << "[ reprojection ] 3-pixel shift, mean 8-bit error: warped " << e.warped << ", not warped " << e.stale
            << "\n";
  EXPECT_GT(e.reprojected, uint64_t(w * h / 2));
  EXPECT_LT(e.warped, 0.05) << "not warped " << e.stale;
  EXPECT_GT(e.stale, 5.0) << "the texture is visible: a shift changes the picture";
}

TEST(Reprojection, ACameraTranslationOverAPlaneWarpsCloseToTheStillImage) {
  // An oblique view, moved sideways and forward: samples land between pixel centres, so the
  // nearest-sample warp is off by up to half a pixel of texture; still far better than not warping.
  const int w = 96, h = 64;
  CameraSpec from = marble_plane()->camera, to = from;
  to.eye += glm::vec3(0.4f, 0.0f, -0.3f);
  to.look_at += glm::vec3(0.4f, 0.0f, -0.3f);
  WarpErrors e = warp_errors(from, to, w, h, 8);
  std::cout << "[ reprojection ] oblique move, mean 8-bit error: warped " << e.warped << ", not warped " << e.stale
            << "\n";
  EXPECT_LT(e.warped, 7.0) << "not warped " << e.stale;
  EXPECT_LT(e.warped, 0.2 * e.stale) << "warped " << e.warped << ", not warped " << e.stale;
}

TEST(Reprojection, TracedPixelsWinOverWarpedOnes) {
  const int w = 32, h = 24;
  Framebuffer fb(ChunkLayout::make(w, h, 256), 256);
  PointCache cache(size_t(w * h));
  Camera camera(marble_plane()->camera, w, h);
  // Pixel 0 holds a sample that projects onto pixel 5; pixel 5 was traced meanwhile.
  Ray r = camera.ray(5.5f, 0.5f);
  cache.store(0, r.origin + 4.0f * r.direction, PointCache::kSurface, 0xff0000ffu, 1);
  Reprojector warp(w, h);
  fb.store(0, fb.slot(5), 0xff00ff00u);
  EXPECT_EQ(warp.warp(cache, fb, camera, 2), 1u);
  EXPECT_EQ(fb.load(0, fb.slot(5)), 0xff0000ffu) << "an unchanged pixel takes the warped sample";
  EXPECT_TRUE(warp.hole(20)) << "no sample landed there";
  EXPECT_FALSE(warp.hole(5));
  // Replace refuses a pixel that changed after the warp read it.
  EXPECT_FALSE(fb.replace(fb.slot(5), 0xff00ff00u, 0xffffffffu));
}

TEST(Engine, AConvergedViewRestsAndWakesForACamera) {
  const int w = 64, h = 48;
  auto scene = marble_plane();
  for (Mode mode : {Mode::frameless, Mode::sync}) {
    Engine engine(2);
    ViewConfig c;
    c.mode = mode;
    c.width = w, c.height = h;
    c.camera = {scene->camera, 0};
    auto view = engine.create_view(scene, c);
    auto rest = [&] {
      auto deadline = std::chrono::steady_clock::now() + 60s;
      while (engine.resting_threads() != 2 && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(1ms);
      return engine.resting_threads() == 2;
    };
    ASSERT_TRUE(rest()) << to_string(mode);
    EXPECT_EQ(view->stats().pixels, uint64_t(w * h)) << to_string(mode) << ": one picture, then nothing";
    CameraSpec moved = scene->camera;
    moved.eye.x += 1.0f;
    view->set_camera({moved, 1});
    ASSERT_TRUE([&] {  // the threads wake at once and render the new camera
      auto deadline = std::chrono::steady_clock::now() + 60s;
      while (view->stats().pixels < uint64_t(2 * w * h) && std::chrono::steady_clock::now() < deadline)
        std::this_thread::sleep_for(1ms);
      return view->stats().pixels >= uint64_t(2 * w * h);
    }()) << to_string(mode);
    ASSERT_TRUE(rest()) << to_string(mode);
    EXPECT_EQ(view->stats().pixels, uint64_t(2 * w * h)) << to_string(mode);
    EXPECT_EQ(view->read_image(), still_rgba(*scene, moved, w, h)) << to_string(mode);
    // A setting wakes them too.
    ViewSettings s = view->settings();
    s.shading = Shading::eyelight;
    view->set_settings(s);
    auto deadline = std::chrono::steady_clock::now() + 60s;
    while (view->stats().pixels < uint64_t(3 * w * h) && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(1ms);
    EXPECT_EQ(view->stats().pixels >= uint64_t(3 * w * h), true) << to_string(mode);
  }
}

// Under ThreadSanitizer: render threads trace and warp while the camera moves from here.
TEST(Frameless, ReprojectionWhileTheCameraMovesIsRaceFree) {
  auto scene = marble_plane();
  Engine engine(2);
  ViewConfig c;
  c.width = 80, c.height = 60;
  c.camera = {scene->camera, 0};
  auto view = engine.create_view(scene, c);
  // Until a warp has written pixels: on a loaded machine the first warps may be slow enough to
  // pause warping, which tries again after a second (bounded in moves and in time).
  const auto give_up = std::chrono::steady_clock::now() + 60s;
  for (uint32_t k = 1; k <= 100000 && view->stats().reprojected == 0 && std::chrono::steady_clock::now() < give_up;
       ++k) {
    CameraSpec moved = scene->camera;
    moved.eye.x += 0.01f * float(k % 200);
    auto until = view->stats().pixels + 500;  // before the camera: its pass may end before the next line
    view->set_camera({moved, k});
    auto deadline = std::chrono::steady_clock::now() + 30s;
    while (view->stats().pixels < until && std::chrono::steady_clock::now() < deadline) std::this_thread::yield();
    (void)view->read_image();
  }
  EXPECT_GT(view->stats().reprojected, 0u);
}

}  // namespace
}  // namespace frameless::engine
