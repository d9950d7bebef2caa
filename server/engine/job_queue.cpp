#include "engine/job_queue.h"

#include <fmt/format.h>

#include <algorithm>

#include "util/check.h"

namespace frameless::engine {

std::vector<uint32_t> job_sizes(uint32_t tiles, int threads, int granularity) {
  FRAMELESS_CHECK(threads > 0 && granularity > 0);
  std::vector<uint32_t> sizes;
  if (tiles == 0) return sizes;
  int64_t size = std::max<int64_t>(1, 2 * int64_t(tiles) / (int64_t(threads) * (granularity + 1)));
  const int64_t decrement = std::max<int64_t>(1, size / granularity);
  int64_t left = tiles;
  for (int round = 0; round < granularity && left > 0; ++round) {
    for (int p = 0; p < threads && left > 0; ++p) {
      int64_t s = std::min(size, left);
      sizes.push_back(uint32_t(s));
      left -= s;
    }
    size = std::max<int64_t>(1, size - decrement);
  }
  while (left > 0) {
    int64_t s = std::min(size, left);
    sizes.push_back(uint32_t(s));
    left -= s;
  }
  return sizes;
}

std::vector<Job> make_jobs(uint32_t tiles, int threads, int granularity) {
  std::vector<Job> jobs;
  uint32_t first = 0;
  for (uint32_t s : job_sizes(tiles, threads, granularity)) {
    jobs.push_back({first, s});
    first += s;
  }
  return jobs;
}

std::string to_string(const std::vector<uint32_t>& sizes) {
  return fmt::format("[{}]", fmt::join(sizes, ", "));
}

}  // namespace frameless::engine
