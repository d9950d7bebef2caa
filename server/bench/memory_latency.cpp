#include "bench/memory_latency.h"

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>

#include "util/check.h"
#include "util/splitmix64.h"

namespace frameless::bench {

std::vector<uint32_t> random_cycle(size_t lines, uint64_t seed) {
  FRAMELESS_CHECK(lines >= 1 && lines <= UINT32_MAX);
  // Sattolo: a shuffle whose swaps never leave an element in place makes one cycle of them all.
  std::vector<uint32_t> order(lines);
  std::iota(order.begin(), order.end(), 0u);
  SplitMix64 rng(seed);
  for (size_t i = lines - 1; i > 0; --i) std::swap(order[i], order[rng.next() % i]);
  std::vector<uint32_t> next(lines);
  for (size_t i = 0; i < lines; ++i) next[order[i]] = order[(i + 1) % lines];
  return next;
}

namespace {

constexpr size_t kLine = 64;
constexpr size_t kLoads = 2'000'000;  // timed per size

struct alignas(kLine) Line {
  const Line* next;
};
static_assert(sizeof(Line) == kLine);

}  // namespace

std::vector<MemoryLatency> measure_memory_latency(const std::vector<size_t>& sizes) {
  std::vector<MemoryLatency> figures;
  for (size_t bytes : sizes) {
    const size_t count = std::max<size_t>(1, bytes / kLine);
    const std::vector<uint32_t> next = random_cycle(count, count);
    std::unique_ptr<Line[]> lines(new Line[count]);
    for (size_t i = 0; i < count; ++i) lines[i].next = &lines[next[i]];
    const Line* at = &lines[0];
    // A lap to warm the caches and the TLB where they can hold the cycle (past them a random load
    // misses anyway, and a lap of 512 MiB would take seconds).
    for (size_t i = 0; i < std::min(count, kLoads); ++i) at = at->next;
    const size_t loads = kLoads;
    const auto start = std::chrono::steady_clock::now();
    for (size_t i = 0; i < loads; ++i) at = at->next;
    const std::chrono::duration<double, std::nano> took = std::chrono::steady_clock::now() - start;
    // The chase's end is used, so the compiler keeps every load.
    FRAMELESS_CHECK(at >= &lines[0] && at < &lines[0] + count);
    figures.push_back({count * kLine, took.count() / double(loads)});
  }
  return figures;
}

}  // namespace frameless::bench
