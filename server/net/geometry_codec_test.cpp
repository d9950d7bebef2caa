#include "net/geometry_codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "engine/engine.h"
#include "net/delta_stream.h"
#include "formats/scene_file.h"

namespace frameless::net {
namespace {

// Every tile of a w x h image, and geometry for them from depth(x, y) (NaN: no camera).
struct Frame {
  TileGrid grid;
  std::vector<uint32_t> tiles;
  DeltaGeometry g;
};

template <typename DepthOf>
Frame frame_of(int w, int h, DepthOf depth_of) {
  Frame f{TileGrid(w, h), {}, {}};
  f.g.cameras.push_back({});
  for (int t = 0; t < f.grid.count(); ++t) {
    f.tiles.push_back(uint32_t(t));
    for (int y = f.grid.y0(t); y < f.grid.y0(t) + f.grid.tile_height(t); ++y)
      for (int x = f.grid.x0(t); x < f.grid.x0(t) + f.grid.tile_width(t); ++x) {
        const float d = depth_of(x, y);
        f.g.depth.push_back(std::isnan(d) ? 0.0f : d);
        f.g.camera_of.push_back(std::isnan(d) ? DeltaGeometry::kNoCamera : 0);
      }
  }
  return f;
}

DeltaGeometry round_trip(const Frame& f, size_t* bytes = nullptr) {
  std::vector<uint8_t> section = encode_geometry(f.g, f.grid, f.tiles);
  if (bytes) *bytes = section.size();
  DeltaGeometry back;
  auto problem = decode_geometry(section.data(), section.size(), f.grid, f.tiles, back);
  EXPECT_FALSE(problem) << *problem;
  return back;
}

TEST(GeometryCodec, DepthRoundTripsWithinItsStatedInverseDepthStep) {
  std::mt19937 random(7);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  const float nearest = 0.37f;
  Frame f = frame_of(70, 45, [&](int x, int y) {
    if ((x * 7 + y * 3) % 23 == 0) return std::numeric_limits<float>::quiet_NaN();  // no camera
    if ((x + y * 5) % 19 == 0) return HUGE_VALF;                                    // the background
    if (x == 5 && y == 5) return nearest;
    return nearest * (1.0f + 2000.0f * unit(random) * unit(random));
  });
  DeltaGeometry back = round_trip(f);
  ASSERT_EQ(back.depth.size(), f.g.depth.size());
  EXPECT_EQ(back.camera_of, f.g.camera_of);
  for (size_t i = 0; i < f.g.depth.size(); ++i) {
    SCOPED_TRACE(testing::Message() << "pixel " << i << ", depth " << f.g.depth[i]);
    if (f.g.camera_of[i] == DeltaGeometry::kNoCamera) {
      EXPECT_EQ(back.depth[i], 0.0f);
    } else if (std::isinf(f.g.depth[i])) {
      EXPECT_TRUE(std::isinf(back.depth[i]));
    } else {
      // The stated error: kDepthCodeNear and a half code steps of inverse depth against the
      // nearest depth, s / 65535 each (plus float rounding of the decoded depth).
      const double step = (kDepthCodeNear + 0.5) / double(kMaxDepthCode);
      const double error = std::abs(double(nearest) / back.depth[i] - double(nearest) / f.g.depth[i]);
      EXPECT_LE(error, step * 1.0001 + 1e-7);
    }
  }
}

TEST(GeometryCodec, AWarpOfTheDecodedPointsIsOffByAtMostTheStatedBound) {
  // A camera at the origin looking down -z at a slanted floor and a far wall; the warp to a camera
  // moved by t across the view moves each pixel by its parallax f t / depth.
  const int w = 320, h = 180;
  const double fov_degrees = 60;
  Frame f = frame_of(w, h, [&](int x, int y) {
    const float depth = y > h / 2 ? 1.5f * float(h) / float(2 * (y - h / 2) + 1) : 40.0f + float(x) * 0.1f;
    return std::min(depth, 200.0f);
  });
  DeltaGeometry back = round_trip(f);
  float nearest = HUGE_VALF;
  for (float d : f.g.depth) nearest = std::min(nearest, d);
  const double focal = double(h) / 2 / std::tan(fov_degrees * M_PI / 360);
  const double t = 0.1 * nearest;
  const double bound = (kDepthCodeNear + 0.5) * focal * t / (double(kMaxDepthCode) * nearest);
  double worst = 0.0;
  for (size_t i = 0; i < f.g.depth.size(); ++i)
    worst = std::max(worst, focal * t * std::abs(1.0 / back.depth[i] - 1.0 / f.g.depth[i]));
  EXPECT_LE(worst, bound * 1.001 + 1e-9) << "a move of a tenth of the nearest depth";
  EXPECT_LT(bound, 0.01) << "well under a pixel";
  RecordProperty("warp_error_px", std::to_string(worst));
}

TEST(GeometryCodec, APlaneCostsAHundredthOfItsFloats) {
  // Inverse depth of a plane is affine in the pixel position: the prediction is exact but for
  // the reconstructed codes' errors (within kDepthCodeNear), which a residual now and then resets.
  Frame f = frame_of(256, 256, [](int x, int y) { return 1.0f / (0.01f + 0.0005f * float(x) + 0.0003f * float(y)); });
  size_t bytes = 0;
  round_trip(f, &bytes);
  EXPECT_LT(double(bytes) / double(256 * 256), 0.05) << bytes << " bytes for 65536 pixels (5 a pixel as floats)";
}

TEST(GeometryCodec, BadSectionsAreRefusedNamingTheProblem) {
  Frame f = frame_of(32, 16, [](int x, int y) { return 1.0f + float(x + y); });
  const std::vector<uint8_t> good = encode_geometry(f.g, f.grid, f.tiles);
  DeltaGeometry g;
  auto refused = [&](std::vector<uint8_t> bytes) {
    auto problem = decode_geometry(bytes.data(), bytes.size(), f.grid, f.tiles, g);
    return problem ? *problem : std::string();
  };
  EXPECT_EQ(refused(good), "");
  auto cut = good;
  cut.pop_back();
  EXPECT_NE(refused(cut), "") << "a cut frame";
  auto nan_scale = good;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::memcpy(&nan_scale[4 + 48], &nan, 4);
  EXPECT_EQ(refused(nan_scale), "geometry depth scale not a positive number");
  auto no_cameras = good;
  no_cameras[0] = 0;  // the pixels name camera 0 of an empty table (the table's bytes then read as scale and frame)
  EXPECT_NE(refused(no_cameras), "");
  EXPECT_NE(refused({1, 0, 0}), "") << "shorter than a camera count";
  // Content for other tiles: the same section against one tile fewer (its planes then end
  // early, and what is read as runs is not).
  std::vector<uint32_t> fewer(f.tiles.begin(), f.tiles.end() - 1);
  auto problem = decode_geometry(good.data(), good.size(), f.grid, fewer, g);
  ASSERT_TRUE(problem);
  EXPECT_NE(*problem, "");
}

TEST(GeometryCodec, OnTheDefaultSceneGeometryIsAQuarterOfTheColourAtMost) {
  // The goal of the compact form, checked where it is stated: 1280x720, the built-in scene, its
  // whole first frame as one delta (zstd colour).
  const int w = 1280, h = 720;
  std::shared_ptr<const Scene> scene = shared_builtin_scene();
  engine::ViewConfig config;
  config.width = w;
  config.height = h;
  config.camera = {scene->camera, 0};
  engine::View view(scene, config, 1);
  for (uint64_t left = view.thread_pixel_count(0), done; left > 0; left -= done)
    if ((done = view.render_quantum(0, uint32_t(left))) == 0) break;
  DeltaStream with, without;
  with.reset(view);
  without.reset(view);
  auto colour = without.next(view, DeltaFormat{Encoding::zstd, 80, false}, 0.0);
  auto both = with.next(view, DeltaFormat{Encoding::zstd, 80, true}, 0.0);
  ASSERT_TRUE(colour && both);
  uint32_t geometry_bytes = 0;
  std::memcpy(&geometry_bytes, &(*both)[36], 4);
  const size_t colour_bytes = colour->size() - kDeltaHeaderBytes - 4 * size_t(TileGrid(w, h).count());
  std::printf("[ geometry ] 1280x720 default scene: geometry %u bytes (%.3f a pixel), zstd colour %zu bytes: %.1f%%\n",
              geometry_bytes, double(geometry_bytes) / (w * h), colour_bytes,
              100.0 * double(geometry_bytes) / double(colour_bytes));
  EXPECT_LE(double(geometry_bytes), 0.25 * double(colour_bytes));
}

}  // namespace
}  // namespace frameless::net
