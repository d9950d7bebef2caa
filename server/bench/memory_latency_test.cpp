#include "bench/memory_latency.h"

#include <gtest/gtest.h>

#include <cmath>

namespace frameless::bench {
namespace {

TEST(MemoryLatency, TheRandomCycleVisitsEveryLineOnceBeforeItCloses) {
  for (size_t lines : {1u, 2u, 3u, 64u, 1000u, 65536u}) {
    const std::vector<uint32_t> next = random_cycle(lines, 7);
    ASSERT_EQ(next.size(), lines);
    std::vector<bool> seen(lines, false);
    uint32_t at = 0;
    for (size_t step = 0; step < lines; ++step) {
      ASSERT_LT(at, lines);
      ASSERT_FALSE(seen[at]) << lines << " lines: line " << at << " again after " << step << " steps";
      seen[at] = true;
      at = next[at];
    }
    EXPECT_EQ(at, 0u) << lines << " lines: the cycle does not close after visiting them all";
  }
}

TEST(MemoryLatency, TheCycleDependsOnTheSeedAndNotOnTheRun) {
  EXPECT_EQ(random_cycle(4096, 1), random_cycle(4096, 1));
  EXPECT_NE(random_cycle(4096, 1), random_cycle(4096, 2));
}

TEST(MemoryLatency, EachSizeGetsAFigureForItsWholeLines) {
  const std::vector<MemoryLatency> figures = measure_memory_latency({64, 100, 1 << 16});
  ASSERT_EQ(figures.size(), 3u);
  EXPECT_EQ(figures[0].bytes, 64u);
  EXPECT_EQ(figures[1].bytes, 64u);  // 100 bytes hold one whole line
  EXPECT_EQ(figures[2].bytes, 65536u);
  for (const MemoryLatency& f : figures)
    EXPECT_TRUE(std::isfinite(f.ns_per_load) && f.ns_per_load > 0.0) << f.bytes << " bytes: " << f.ns_per_load;
}

}  // namespace
}  // namespace frameless::bench
