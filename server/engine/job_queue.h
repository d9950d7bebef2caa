#pragma once
// The synchronous mode's work queue (section 2.1): a frame's 32x4-pixel tiles grouped into a
// static set of jobs whose sizes shrink linearly, so big jobs keep synchronization rare and the
// small ones at the end balance the load. Sized as Manta's WorkQueue (Parker 1997).

#include <cstdint>
#include <string>
#include <vector>

namespace frameless::engine {

inline constexpr int kTileWidth = 32;
inline constexpr int kTileHeight = 4;

struct Job {
  uint32_t first_tile = 0;
  uint32_t tile_count = 0;
};

// For N tiles, P threads and granularity g: first size S0 = 2N / (P (g + 1)) and decrement
// d = S0 / g (both at least 1); g rounds of P jobs each, the size dropping by d after each
// round (never below 1); whatever remains goes out at the last size.
std::vector<uint32_t> job_sizes(uint32_t tiles, int threads, int granularity = 5);

// The jobs of a frame: consecutive tile ranges of the given sizes, in row-major tile order.
std::vector<Job> make_jobs(uint32_t tiles, int threads, int granularity = 5);

std::string to_string(const std::vector<uint32_t>& sizes);

}  // namespace frameless::engine
