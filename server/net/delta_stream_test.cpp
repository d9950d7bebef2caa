#include "net/delta_stream.h"

#include <gtest/gtest.h>

#include "scene/scene_file.h"

namespace frameless::net {
namespace {

std::shared_ptr<const Scene> scene() {
  static std::shared_ptr<const Scene> s = std::make_shared<Scene>(load_builtin_scene());
  return s;
}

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
  EXPECT_FALSE(stream.next(view, Encoding::raw, 80, 0.0)) << "nothing rendered yet";
  render_pass(view, 2);
  auto first = stream.next(view, Encoding::raw, 80, 0.0);
  ASSERT_TRUE(first);
  EXPECT_FALSE(stream.next(view, Encoding::raw, 80, 0.0)) << "converged: nothing changes";
  view.set_camera({scene()->camera, 1});  // the same view again: rendered again
  render_pass(view, 2);
  ASSERT_TRUE(stream.next(view, Encoding::raw, 80, 0.0));
  view.set_camera({scene()->camera, 2});
  render_pass(view, 2);
  EXPECT_FALSE(stream.next(view, Encoding::raw, 80, 0.0)) << "two unacknowledged: no third";
  EXPECT_EQ(stream.unacked(), 2u);
  EXPECT_FALSE(stream.ack(3)) << "never sent";
  ASSERT_TRUE(stream.ack(2));
  auto resumed = stream.next(view, Encoding::raw, 80, 0.0);
  ASSERT_TRUE(resumed);
  DecodeResult d = decode_delta(resumed->data(), resumed->size());
  ASSERT_TRUE(d.delta) << d.error;
  EXPECT_EQ(d.delta->tiles.size(), size_t(TileGrid(48, 32).count())) << "every tile changed meanwhile";
  EXPECT_EQ(d.delta->sequence, 3u);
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
  auto da = a.next(view, snapshot, Encoding::zstd, 80, 5.0, nullptr, &cache, &shared);
  auto db = b.next(view, snapshot, Encoding::zstd, 80, 6.0, nullptr, &cache, &shared);
  ASSERT_TRUE(da && db);
  EXPECT_EQ(shared.reused, 1u) << "b's delta came from a's";
  EXPECT_FALSE(a.next(view, snapshot, Encoding::zstd, 80, 5.0, nullptr, &cache, &shared)) << "already sent";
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

}  // namespace
}  // namespace frameless::net
