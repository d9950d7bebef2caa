#include "net/delta_stream.h"

#include <gtest/gtest.h>

#include <cmath>
#include <algorithm>
#include <functional>

#include <glm/geometric.hpp>

#include <atomic>
#include <chrono>
#include <thread>

#include "engine/engine.h"
#include "net/geometry_codec.h"
#include "formats/scene_file.h"

namespace frameless::net {
namespace {

std::shared_ptr<const Scene> scene() { return shared_builtin_scene(); }

engine::ViewConfig config(int w, int h) {
  engine::ViewConfig c;
  c.width = w;
  c.height = h;
  c.camera = {scene()->camera, 0};
  return c;
}

// One full pass of every thread's pixels on the calling thread (none once the View converged).
void render_pass(engine::View& view, int threads) {
  for (int t = 0; t < threads; ++t)
    for (uint64_t left = view.thread_pixel_count(t), done; left > 0; left -= done)
      if ((done = view.render_quantum(t, uint32_t(left))) == 0) break;
}

TEST(DeltaStream, AStalledClientGetsNothingPastTheLimitAndEverythingAfterItsAck) {
  engine::View view(scene(), config(48, 32), 2);
  DeltaStream stream;
  stream.reset(view);
  EXPECT_FALSE(stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0)) << "nothing rendered yet";
  render_pass(view, 2);
  auto first = stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0);
  ASSERT_TRUE(first);
  EXPECT_FALSE(stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0)) << "converged: nothing changes";
  view.set_camera({scene()->camera, 1});  // the same view again: rendered again
  render_pass(view, 2);
  ASSERT_TRUE(stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0));
  for (uint32_t c = 2; c < kMaxUnackedDeltas; ++c) {
    view.set_camera({scene()->camera, c});
    render_pass(view, 2);
    ASSERT_TRUE(stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0)) << "delta " << c;
  }
  view.set_camera({scene()->camera, kMaxUnackedDeltas});
  render_pass(view, 2);
  EXPECT_FALSE(stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0)) << "all unacknowledged: no more";
  EXPECT_EQ(stream.unacked(), kMaxUnackedDeltas);
  EXPECT_FALSE(stream.ack(kMaxUnackedDeltas + 1)) << "never sent";
  ASSERT_TRUE(stream.ack(kMaxUnackedDeltas));
  auto resumed = stream.next(view, DeltaFormat{Encoding::raw, 80}, 0.0);
  ASSERT_TRUE(resumed);
  DecodeResult d = decode_delta(resumed->data(), resumed->size());
  ASSERT_TRUE(d.delta) << d.error;
  EXPECT_EQ(d.delta->tiles.size(), size_t(TileGrid(48, 32).count())) << "every tile changed meanwhile";
  EXPECT_EQ(d.delta->sequence, kMaxUnackedDeltas + 1);
}

// Each pixel's point rebuilt from a geometry delta as PROTOCOL.md says: eye + depth dir, dir
// through the pixel's centre of the camera it names.
glm::vec3 rebuilt_point(const DeltaGeometry& g, size_t i, int x, int y) {
  const auto& c = g.cameras[g.camera_of[i]];
  const glm::vec3 eye{c[0], c[1], c[2]}, top_left{c[3], c[4], c[5]}, right{c[6], c[7], c[8]}, down{c[9], c[10], c[11]};
  const glm::vec3 dir = top_left + (float(x) + 0.5f) * right + (float(y) + 0.5f) * down;
  return std::isinf(g.depth[i]) ? dir : eye + g.depth[i] * dir;
}

TEST(DeltaStream, GeometryRebuildsEveryPixelsTracedPointWithTheCameraItWasTracedWith) {
  const int w = 40, h = 24;
  engine::View view(scene(), config(w, h), 1);
  DeltaStream stream;
  stream.reset(view);
  render_pass(view, 1);
  // Half of the pixels again with another camera: the delta's table then holds two.
  CameraSpec moved = scene()->camera;
  moved.eye += glm::vec3(0.3f, 0.1f, 0.0f);
  view.set_camera({moved, 1});
  view.render_quantum(0, view.thread_pixel_count(0) / 2);
  auto bytes = stream.next(view, DeltaFormat{Encoding::zstd, 80, true}, 0.0);
  ASSERT_TRUE(bytes);
  DecodeResult r = decode_delta(bytes->data(), bytes->size());
  ASSERT_TRUE(r.delta) << r.error;
  ASSERT_TRUE(r.delta->geometry);
  const DeltaGeometry& g = *r.delta->geometry;
  EXPECT_EQ(g.cameras.size(), 2u);
  TileGrid grid(w, h);
  const engine::PointCache& points = *view.points();
  // Depth comes as inverse depth against the delta's nearest, within kDepthCodeNear + 0.5 steps
  // of 1/65535 (geometry_codec.h): the traced depths, and the nearest of them, to hold it to.
  std::vector<float> traced_depth;
  for (uint32_t t : r.delta->tiles)
    for (int y = grid.y0(int(t)); y < grid.y0(int(t)) + grid.tile_height(int(t)); ++y)
      for (int x = grid.x0(int(t)); x < grid.x0(int(t)) + grid.tile_width(int(t)); ++x) {
        const size_t k = traced_depth.size();
        glm::vec3 traced;
        uint32_t kind, rgba;
        const bool surface = points.load(uint32_t(y * w + x), traced, kind, rgba) && kind != engine::PointCache::kBackground &&
                             g.camera_of[k] != DeltaGeometry::kNoCamera;
        float depth = HUGE_VALF;
        if (surface) {
          const auto& c = g.cameras[g.camera_of[k]];
          const glm::vec3 eye{c[0], c[1], c[2]};
          const glm::vec3 dir = glm::vec3{c[3], c[4], c[5]} + (float(x) + 0.5f) * glm::vec3{c[6], c[7], c[8]} +
                                (float(y) + 0.5f) * glm::vec3{c[9], c[10], c[11]};
          depth = glm::length(traced - eye) / glm::length(dir);
        }
        traced_depth.push_back(depth);
      }
  const float nearest = *std::min_element(traced_depth.begin(), traced_depth.end());
  size_t i = 0, background = 0, per_camera[2] = {0, 0};
  for (uint32_t t : r.delta->tiles)
    for (int y = grid.y0(int(t)); y < grid.y0(int(t)) + grid.tile_height(int(t)); ++y)
      for (int x = grid.x0(int(t)); x < grid.x0(int(t)) + grid.tile_width(int(t)); ++x, ++i) {
        SCOPED_TRACE(testing::Message() << "pixel " << x << "," << y);
        const uint32_t p = uint32_t(y * w + x);
        glm::vec3 traced;
        uint32_t kind, rgba;
        ASSERT_TRUE(points.load(p, traced, kind, rgba));
        ASSERT_NE(g.camera_of[i], DeltaGeometry::kNoCamera);
        ++per_camera[g.camera_of[i]];
        // The camera named is the one the sample was traced with.
        const CameraSpec spec = *view.camera_at(points.camera(p));
        EXPECT_EQ(g.cameras[g.camera_of[i]][0], spec.eye.x);
        const glm::vec3 rebuilt = rebuilt_point(g, i, x, y);
        if (kind == engine::PointCache::kBackground) {
          ++background;
          EXPECT_TRUE(std::isinf(g.depth[i]));
          EXPECT_LT(glm::length(glm::normalize(rebuilt) - traced), 1e-5f);
        } else {
          const double step = (kDepthCodeNear + 0.5) / double(kMaxDepthCode);
          EXPECT_LE(std::abs(double(nearest) / g.depth[i] - double(nearest) / traced_depth[i]), step * 1.001 + 1e-5);
          // The point itself is along the ray of its pixel.
          EXPECT_LT(glm::length(glm::normalize(rebuilt - glm::vec3(g.cameras[g.camera_of[i]][0], g.cameras[g.camera_of[i]][1],
                                                                   g.cameras[g.camera_of[i]][2])) -
                                glm::normalize(traced - glm::vec3(g.cameras[g.camera_of[i]][0], g.cameras[g.camera_of[i]][1],
                                                                  g.cameras[g.camera_of[i]][2]))),
                    1e-4f);
        }
      }
  EXPECT_EQ(i, size_t(w * h));
  EXPECT_GT(background, 0u) << "the built-in scene shows sky at the top";
  EXPECT_GT(per_camera[0], 0u);
  EXPECT_GT(per_camera[1], 0u);

  // A client without geometry gets none; a sync View has none to give.
  auto plain = DeltaStream();
  plain.reset(view);
  auto without = plain.next(view, DeltaFormat{Encoding::raw, 80, false}, 0.0);
  ASSERT_TRUE(without);
  EXPECT_EQ((*without)[5], 0) << "no flags";
  EXPECT_FALSE(decode_delta(without->data(), without->size()).delta->geometry);
  engine::ViewConfig sync_config = config(w, h);
  sync_config.mode = engine::Mode::sync;
  engine::View sync(scene(), sync_config, 1);
  DeltaStream sync_stream;
  sync_stream.reset(sync);
  for (int k = 0; k < 1000 && sync.frames_completed() == 0; ++k) sync.render_quantum(0, 1 << 20);
  auto frame = sync_stream.next(sync, DeltaFormat{Encoding::raw, 80, true}, 0.0);
  ASSERT_TRUE(frame);
  EXPECT_FALSE(decode_delta(frame->data(), frame->size()).delta->geometry);
}

// The network thread reads the point cache and the camera history while render threads write
// them and cameras arrive (run under ThreadSanitizer by make test-tsan).
TEST(DeltaStream, GeometryIsReadWhileTheCameraMovesWithoutRaces) {
  engine::Engine engine(2);
  auto view = engine.create_view(scene(), config(64, 48));
  DeltaStream stream;
  stream.reset(*view);
  std::atomic<bool> done{false};
  std::thread steering([&] {
    for (uint32_t k = 1; k <= 200 && !done.load(); ++k) {
      CameraSpec c = scene()->camera;
      c.eye.x += 0.01f * float(k % 20);
      view->set_camera({c, k});
      std::this_thread::sleep_for(std::chrono::microseconds(300));
    }
  });
  size_t deltas = 0, with_cameras = 0;
  for (int i = 0; i < 400 && deltas < 60; ++i) {
    if (auto bytes = stream.next(*view, DeltaFormat{Encoding::raw, 80, true}, 0.0)) {
      DecodeResult r = decode_delta(bytes->data(), bytes->size());
      ASSERT_TRUE(r.delta && r.delta->geometry) << r.error;
      with_cameras += !r.delta->geometry->cameras.empty();
      ASSERT_TRUE(stream.ack(r.delta->sequence));
      ++deltas;
    }
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  done = true;
  steering.join();
  EXPECT_GT(deltas, 0u);
  EXPECT_GT(with_cameras, 0u);
}

TEST(DeltaStream, TurningGeometryOnResendsEveryTile) {
  engine::View view(scene(), config(48, 32), 1);
  DeltaStream stream;
  stream.reset(view);
  render_pass(view, 1);
  ASSERT_TRUE(stream.next(view, DeltaFormat{Encoding::raw, 80, false}, 0.0));
  ASSERT_TRUE(stream.ack(1));
  EXPECT_FALSE(stream.next(view, DeltaFormat{Encoding::raw, 80, false}, 0.0)) << "converged";
  stream.resend_all();
  auto again = stream.next(view, DeltaFormat{Encoding::raw, 80, true}, 0.0);
  ASSERT_TRUE(again);
  DecodeResult r = decode_delta(again->data(), again->size());
  ASSERT_TRUE(r.delta && r.delta->geometry);
  EXPECT_EQ(r.delta->tiles.size(), size_t(TileGrid(48, 32).count()));
}

TEST(DeltaStream, ClientsOfOneSessionShareTheDeltaOfTheSameSnapshot) {
  engine::View view(scene(), config(64, 48), 1);
  TileCache cache;
  TileGrid grid(64, 48);
  cache.reset(grid.count(), grid.tile_size);
  SharedDeltas shared;
  DeltaStream a, b;
  a.reset(view);
  b.reset(view);
  b.camera_sent(1, 41, 123.0);  // b steered: session camera 1 is its camera 41
  view.set_camera({scene()->camera, 1});
  render_pass(view, 1);
  ChunkSnapshot snapshot;
  snapshot.take(view, 1);
  auto da = a.next(view, snapshot, DeltaFormat{Encoding::zstd, 80}, 5.0, nullptr, &cache, &shared);
  auto db = b.next(view, snapshot, DeltaFormat{Encoding::zstd, 80}, 6.0, nullptr, &cache, &shared);
  ASSERT_TRUE(da && db);
  EXPECT_EQ(shared.reused, 1u) << "b's delta came from a's";
  EXPECT_FALSE(a.next(view, snapshot, DeltaFormat{Encoding::zstd, 80}, 5.0, nullptr, &cache, &shared)) << "already sent";
  DecodeResult ra = decode_delta(da->data(), da->size()), rb = decode_delta(db->data(), db->size());
  ASSERT_TRUE(ra.delta && rb.delta);
  EXPECT_EQ(ra.delta->rgb, rb.delta->rgb);
  EXPECT_EQ(ra.delta->tiles, rb.delta->tiles);
  EXPECT_EQ(ra.delta->camera_sequence, 0u) << "a sent no camera";
  EXPECT_EQ(rb.delta->camera_sequence, 41u) << "b's own camera sequence and time are echoed";
  EXPECT_EQ(rb.delta->camera_client_time, 123.0);
  EXPECT_EQ(ra.delta->server_time_ms, 5.0);
  // The pixels are the View's, through the cache or not.
  std::vector<uint32_t> image = view.read_image();
  const uint8_t* rgb = ra.delta->rgb.data();
  for (uint32_t t : ra.delta->tiles)
    for (int y = grid.y0(int(t)); y < grid.y0(int(t)) + grid.tile_height(int(t)); ++y)
      for (int x = grid.x0(int(t)); x < grid.x0(int(t)) + grid.tile_width(int(t)); ++x, rgb += 3)
        ASSERT_EQ(uint32_t(rgb[0]) | uint32_t(rgb[1]) << 8 | uint32_t(rgb[2]) << 16 | 0xff000000u,
                  image[size_t(y) * 64 + size_t(x)])
            << "pixel " << x << "," << y;
}

TEST(DeltaStream, ADeltaOverItsBudgetCarriesTheMostChangedTilesFirstAndTheRestFollow) {
  const int w = 128, h = 96;
  engine::View view(scene(), config(w, h), 1);
  const TileGrid grid(w, h);
  DeltaStream stream;
  stream.reset(view);
  render_pass(view, 1);
  std::vector<uint32_t> shown(size_t(w * h), 0);  // what the client has
  auto apply = [&](const std::vector<uint8_t>& bytes) {
    DecodeResult r = decode_delta(bytes.data(), bytes.size());
    EXPECT_TRUE(r.delta) << r.error;
    const uint8_t* rgb = r.delta->rgb.data();
    for (uint32_t t : r.delta->tiles)
      for (int y = grid.y0(int(t)); y < grid.y0(int(t)) + grid.tile_height(int(t)); ++y)
        for (int x = grid.x0(int(t)); x < grid.x0(int(t)) + grid.tile_width(int(t)); ++x, rgb += 3)
          shown[size_t(y * w + x)] = uint32_t(rgb[0]) | uint32_t(rgb[1]) << 8 | uint32_t(rgb[2]) << 16 | 0xff000000u;
    EXPECT_TRUE(stream.ack(r.delta->sequence));
    return r.delta->tiles;
  };
  const DeltaFormat raw{Encoding::raw, 80};
  auto first = stream.next(view, raw, 0.0);
  ASSERT_TRUE(first);
  ASSERT_EQ(apply(*first).size(), size_t(grid.count())) << "no budget: the whole change";

  // The camera moves: every tile is traced again; those on the objects' edges change most.
  CameraSpec moved = scene()->camera;
  moved.eye += glm::vec3(0.25f, 0.1f, 0.0f);
  view.set_camera({moved, 1});
  render_pass(view, 1);
  const std::vector<uint32_t> now = view.read_image();
  std::vector<double> distance(size_t(grid.count()), 0.0);
  for (int t = 0; t < grid.count(); ++t)
    for (int y = grid.y0(t); y < grid.y0(t) + grid.tile_height(t); ++y)
      for (int x = grid.x0(t); x < grid.x0(t) + grid.tile_width(t); ++x)
        for (int c = 0; c < 3; ++c)
          distance[size_t(t)] += std::abs(int(now[size_t(y * w + x)] >> (8 * c) & 255) -
                                          int(shown[size_t(y * w + x)] >> (8 * c) & 255));

  // A budget of an eighth of the frame (raw: 3 bytes a pixel): that many tiles, the most changed.
  const size_t budget = size_t(w * h * 3 / 8);
  DeltaStats stats;
  auto part = stream.next(view, raw, 0.0, &stats, budget);
  ASSERT_TRUE(part);
  const std::vector<uint32_t> sent = apply(*part);
  // (The size a pixel takes is learned from the deltas sent, headers and tile lists included.)
  EXPECT_LE(sent.size(), size_t(grid.count() / 8));
  EXPECT_GE(sent.size(), size_t(grid.count() / 8 - 1));
  EXPECT_EQ(stats.chunks_left, uint64_t(grid.count()) - sent.size());
  std::vector<double> ranked = distance;
  std::sort(ranked.begin(), ranked.end(), std::greater<>());
  // The choice reads a signature of 4x4 samples, not every pixel: each tile it sent is among the
  // quarter that changed most.
  for (uint32_t t : sent)
    EXPECT_GE(distance[t], ranked[size_t(grid.count() / 4)]) << "tile " << t << " changed little, yet was sent first";

  // The rest follow, within the budget, until the client has exactly the View's picture.
  std::vector<int> times_sent(size_t(grid.count()), 0);
  for (uint32_t t : sent) ++times_sent[t];
  for (int round = 0; round < 64; ++round) {
    auto more = stream.next(view, raw, 0.0, &stats, budget);
    if (!more) break;
    const std::vector<uint32_t> tiles = apply(*more);
    EXPECT_LE(tiles.size() * 256 * 3, budget);
    for (uint32_t t : tiles) ++times_sent[t];
  }
  for (int t = 0; t < grid.count(); ++t) EXPECT_EQ(times_sent[size_t(t)], 1) << "tile " << t;
  EXPECT_EQ(shown, now);
}

TEST(DeltaStream, ADeltaOfABudgetsChoiceIsNotSharedWithTheSessionsOtherClients) {
  engine::View view(scene(), config(64, 48), 1);
  SharedDeltas shared;
  DeltaStream a, b;
  a.reset(view);
  b.reset(view);
  render_pass(view, 1);
  ChunkSnapshot snapshot;
  snapshot.take(view, 1);
  const DeltaFormat raw{Encoding::raw, 80};
  auto da = a.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared, 2000);
  auto db = b.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared, 2000);
  ASSERT_TRUE(da && db);
  EXPECT_EQ(shared.reused, 0u);
  // A whole delta after the partial ones is this client's own too: a's chunks are not b's.
  auto rest_a = a.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared);
  auto rest_b = b.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared);
  ASSERT_TRUE(rest_a && rest_b);
  EXPECT_EQ(shared.reused, 0u);
  DecodeResult r = decode_delta(rest_a->data(), rest_a->size());
  ASSERT_TRUE(r.delta);
  EXPECT_EQ(r.delta->tiles.size(), size_t(TileGrid(64, 48).count()) - 2) << "2000 bytes held two tiles";
  // From here on both are at the snapshot: the next whole delta is shared again.
  view.set_camera({scene()->camera, 1});
  render_pass(view, 1);
  snapshot.take(view, 2);
  shared.clear();
  ASSERT_TRUE(a.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared));
  ASSERT_TRUE(b.next(view, snapshot, raw, 0.0, nullptr, nullptr, &shared));
  EXPECT_EQ(shared.reused, 1u);
}

}  // namespace
}  // namespace frameless::net
