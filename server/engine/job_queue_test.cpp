#include "engine/job_queue.h"

#include <gtest/gtest.h>

#include <numeric>

namespace frameless::engine {
namespace {

TEST(JobQueue, MatchesTheReferenceSizing) {
  // 512x512 is 16 x 128 = 2048 tiles; P = 2, g = 5: S0 = 4096 / 12 = 341, d = 68; five rounds of
  // two jobs (341, 273, 205, 137, 69), the last cut to what is left. Worked by hand from
  // Manta's WorkQueue::fill.
  std::vector<uint32_t> want = {341, 341, 273, 273, 205, 205, 137, 137, 69, 67};
  EXPECT_EQ(job_sizes(2048, 2, 5), want) << to_string(job_sizes(2048, 2, 5));
  // 100 tiles, 4 threads: S0 = 200 / 24 = 8, d = 1: rounds of 8, 7, 6, then 5s until 1 is left.
  std::vector<uint32_t> want2 = {8, 8, 8, 8, 7, 7, 7, 7, 6, 6, 6, 6, 5, 5, 5, 1};
  EXPECT_EQ(job_sizes(100, 4, 5), want2) << to_string(job_sizes(100, 4, 5));
}

TEST(JobQueue, SizesShrinkLinearlyAndCoverTheFrameExactly) {
  for (uint32_t tiles : {1u, 7u, 120u, 2048u, 7200u, 100000u}) {
    for (int threads : {1, 2, 3, 8, 64}) {
      std::vector<uint32_t> sizes = job_sizes(tiles, threads, 5);
      EXPECT_EQ(std::accumulate(sizes.begin(), sizes.end(), 0ull), tiles) << tiles << " tiles, " << threads;
      for (size_t i = 1; i < sizes.size(); ++i) EXPECT_LE(sizes[i], sizes[i - 1]) << to_string(sizes);
      for (uint32_t s : sizes) EXPECT_GE(s, 1u);
      // Linear: within the g rounds, every drop between rounds is the same decrement.
      std::vector<uint32_t> drops;
      for (size_t i = size_t(threads); i < std::min(sizes.size() - 1, size_t(5 * threads)); i += size_t(threads))
        if (sizes[i] > 1 && sizes[i - 1] != sizes[i]) drops.push_back(sizes[i - 1] - sizes[i]);
      for (uint32_t d : drops) EXPECT_EQ(d, drops.front()) << to_string(sizes);
    }
  }
}

TEST(JobQueue, JobsAreConsecutiveTileRanges) {
  std::vector<Job> jobs = make_jobs(2048, 2);
  uint32_t next = 0;
  for (const Job& j : jobs) {
    EXPECT_EQ(j.first_tile, next);
    next += j.tile_count;
  }
  EXPECT_EQ(next, 2048u);
}

}  // namespace
}  // namespace frameless::engine
