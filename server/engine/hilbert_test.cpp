#include "engine/hilbert.h"

#include <gtest/gtest.h>

#include <cstdlib>

#include "engine/pixel_partition.h"

namespace frameless::engine {
namespace {

struct Size {
  int w, h;
};

class HilbertSizes : public testing::TestWithParam<Size> {};

TEST_P(HilbertSizes, CoversEveryPixelExactlyOnce) {
  auto [w, h] = GetParam();
  std::vector<uint32_t> order = hilbert_order(w, h);
  ASSERT_EQ(order.size(), size_t(w) * size_t(h));
  std::vector<int> seen(order.size(), 0);
  for (uint32_t p : order) {
    ASSERT_LT(p, order.size());
    ++seen[p];
  }
  for (size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 1) << "pixel " << i << " of " << w << "x" << h;
}

TEST_P(HilbertSizes, StepsAreToNeighbours) {
  // The generalized curve moves to a 4-neighbour except for rare diagonal steps on odd sizes.
  auto [w, h] = GetParam();
  std::vector<uint32_t> order = hilbert_order(w, h);
  size_t diagonal = 0;
  for (size_t i = 1; i < order.size(); ++i) {
    int dx = std::abs(int(order[i] % w) - int(order[i - 1] % w));
    int dy = std::abs(int(order[i] / w) - int(order[i - 1] / w));
    ASSERT_LE(std::max(dx, dy), 1) << "jump at step " << i << " of " << w << "x" << h;
    diagonal += (dx + dy == 2);
  }
  EXPECT_LE(diagonal, order.size() / 50 + 2) << w << "x" << h;
}

INSTANTIATE_TEST_SUITE_P(Sizes, HilbertSizes,
                         testing::Values(Size{1, 1}, Size{7, 5}, Size{5, 7}, Size{2, 1}, Size{1, 9}, Size{16, 16},
                                         Size{64, 64}, Size{640, 480}, Size{1280, 720}, Size{333, 101}));

TEST(Hilbert, PowerOfTwoChunksAreSquares) {
  // On a 64x64 image, every aligned run of 4^k pixels fills a 2^k x 2^k square.
  ChunkLayout layout = ChunkLayout::make(64, 64, 256);
  for (const Chunk& c : layout.chunks) {
    int x0 = 64, y0 = 64, x1 = 0, y1 = 0;
    for (uint32_t i = 0; i < c.size; ++i) {
      int x = int(layout.order[c.begin + i] % 64), y = int(layout.order[c.begin + i] / 64);
      x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
    }
    EXPECT_EQ(x1 - x0 + 1, 16) << layout.to_string();
    EXPECT_EQ(y1 - y0 + 1, 16) << layout.to_string();
  }
}

}  // namespace
}  // namespace frameless::engine
