#pragma once
// `frameless bench --memory-latency`: how long a load takes when each waits on the one before (a
// pointer chase around a random cycle of cache lines), against how much memory the cycle spans.
// It shows where the caches this process gets end (on a shared virtual machine far less than the
// CPU's own) and what a ray whose nodes and spheres lie beyond them waits per step: the ceiling
// the scaling benchmarks (docs/make_scaling.py) run into. Pages are the process's own (the
// binary takes no transparent huge pages), as the renderer's are.

#include <cstddef>
#include <cstdint>
#include <vector>

namespace frameless::bench {

// next[i] is the line after line i; following next from any line visits all `lines` once before
// it returns (Sattolo's shuffle), in an order fixed by `seed`.
std::vector<uint32_t> random_cycle(size_t lines, uint64_t seed);

struct MemoryLatency {
  size_t bytes;        // the cycle's span
  double ns_per_load;  // over two million loads, after a warm-up of a lap (or as many)
};

// One figure per size in bytes (each a whole number of 64-byte lines, at least one).
std::vector<MemoryLatency> measure_memory_latency(const std::vector<size_t>& sizes);

}  // namespace frameless::bench
