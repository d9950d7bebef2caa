#include "engine/pixel_partition.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

namespace frameless::engine {
namespace {

struct Case {
  int w, h, chunk, threads;
};

class Partition : public testing::TestWithParam<Case> {};

TEST_P(Partition, ChunksAreContiguousAndThreadsBalanced) {
  auto [w, h, chunk_size, threads] = GetParam();
  ChunkLayout layout = ChunkLayout::make(w, h, chunk_size);
  // Chunks tile the curve in order, with no gaps or overlaps.
  uint32_t next = 0;
  const bool square = chunk_size == 1 || chunk_size == 4 || chunk_size == 16 || chunk_size == 64 || chunk_size == 256;
  for (size_t c = 0; c < layout.chunks.size(); ++c) {
    const Chunk& chunk = layout.chunks[c];
    EXPECT_EQ(chunk.begin, next) << layout.to_string();
    EXPECT_GT(chunk.size, 0u);
    EXPECT_LE(chunk.size, uint32_t(chunk_size));
    if (square) {
      // A square tile of the image, cut at its edges: the chunk fills its bounding box.
      int x0 = w, y0 = h, x1 = -1, y1 = -1;
      for (uint32_t i = 0; i < chunk.size; ++i) {
        int x = int(layout.order[chunk.begin + i] % uint32_t(w)), y = int(layout.order[chunk.begin + i] / uint32_t(w));
        x0 = std::min(x0, x), y0 = std::min(y0, y), x1 = std::max(x1, x), y1 = std::max(y1, y);
      }
      EXPECT_EQ(uint32_t((x1 - x0 + 1) * (y1 - y0 + 1)), chunk.size) << "chunk " << c << " of " << layout.to_string();
      int side = int(std::lround(std::sqrt(double(chunk_size))));
      EXPECT_EQ(x0 % side, 0);
      EXPECT_EQ(y0 % side, 0);
    } else if (c + 1 < layout.chunks.size()) {
      EXPECT_EQ(chunk.size, uint32_t(chunk_size)) << "runs along the curve are full but the last";
    }
    next += chunk.size;
  }
  EXPECT_EQ(next, uint32_t(w * h));

  // With equal chunks (no cut edge tiles) the dealing is plain round-robin.
  bool all_full = true;
  for (size_t c = 0; c + 1 < layout.chunks.size(); ++c) all_full &= layout.chunks[c].size == uint32_t(chunk_size);
  std::vector<ThreadChunks> parts = partition_chunks(layout, threads, 42);
  ASSERT_EQ(parts.size(), size_t(threads));
  std::vector<int> owner(layout.chunks.size(), -1);
  uint32_t lo = UINT32_MAX, hi = 0;
  for (int t = 0; t < threads; ++t) {
    uint32_t pixels = 0;
    for (uint32_t c : parts[size_t(t)].chunks) {
      ASSERT_EQ(owner[c], -1) << "chunk " << c << " dealt twice";
      owner[c] = t;
      if (all_full) {
        EXPECT_EQ(int(c % uint32_t(threads)), t) << "round-robin along the curve";
      }
      pixels += layout.chunks[c].size;
    }
    EXPECT_EQ(pixels, parts[size_t(t)].pixel_count);
    lo = std::min(lo, pixels), hi = std::max(hi, pixels);
  }
  for (size_t c = 0; c < owner.size(); ++c) EXPECT_NE(owner[c], -1) << "chunk " << c << " not dealt";
  EXPECT_LE(hi - lo, uint32_t(chunk_size)) << "threads' pixel counts differ by more than one chunk";
}

INSTANTIATE_TEST_SUITE_P(Sizes, Partition,
                         testing::Values(Case{1, 1, 256, 2}, Case{7, 5, 4, 3}, Case{640, 480, 256, 2},
                                         Case{1280, 720, 256, 7}, Case{1280, 720, 64, 16}, Case{333, 101, 100, 4},
                                         Case{333, 101, 256, 4}, Case{1000, 1, 16, 3}));

TEST(Partition, SameSeedSamePermutationOtherSeedAnother) {
  ChunkLayout layout = ChunkLayout::make(640, 480, 256);
  auto a = partition_chunks(layout, 2, 7), b = partition_chunks(layout, 2, 7), c = partition_chunks(layout, 2, 8);
  for (int t = 0; t < 2; ++t) {
    EXPECT_EQ(a[size_t(t)].chunks, b[size_t(t)].chunks);
    EXPECT_NE(a[size_t(t)].chunks, c[size_t(t)].chunks);
    std::vector<uint32_t> sorted = a[size_t(t)].chunks;
    std::sort(sorted.begin(), sorted.end());
    EXPECT_NE(sorted, a[size_t(t)].chunks) << "the chunks are permuted, not in curve order";
  }
}

}  // namespace
}  // namespace frameless::engine
