#include "engine/pixel_partition.h"

#include <gtest/gtest.h>

#include <algorithm>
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
  for (size_t c = 0; c < layout.chunks.size(); ++c) {
    EXPECT_EQ(layout.chunks[c].begin, next) << layout.to_string();
    if (c + 1 < layout.chunks.size()) {
      EXPECT_EQ(layout.chunks[c].size, uint32_t(chunk_size));
    }
    next += layout.chunks[c].size;
  }
  EXPECT_EQ(next, uint32_t(w * h));

  std::vector<ThreadChunks> parts = partition_chunks(layout, threads, 42);
  ASSERT_EQ(parts.size(), size_t(threads));
  std::vector<int> owner(layout.chunks.size(), -1);
  uint32_t lo = UINT32_MAX, hi = 0;
  for (int t = 0; t < threads; ++t) {
    uint32_t pixels = 0;
    for (uint32_t c : parts[size_t(t)].chunks) {
      ASSERT_EQ(owner[c], -1) << "chunk " << c << " dealt twice";
      owner[c] = t;
      EXPECT_EQ(int(c % uint32_t(threads)), t) << "round-robin along the curve";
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
                                         Case{1280, 720, 256, 7}, Case{1280, 720, 64, 16}, Case{333, 101, 100, 4}));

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
