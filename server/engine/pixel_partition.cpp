#include "engine/pixel_partition.h"

#include <fmt/format.h>

#include "engine/hilbert.h"
#include "util/check.h"

namespace frameless::engine {
namespace {

// splitmix64, so permutations are identical on every platform and standard library.
uint64_t mix(uint64_t& state) {
  uint64_t z = (state += 0x9e3779b97f4a7c15ull);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
  return z ^ (z >> 31);
}

}  // namespace

ChunkLayout ChunkLayout::make(int width, int height, int chunk_size) {
  FRAMELESS_CHECK(chunk_size > 0);
  ChunkLayout layout;
  layout.width = width;
  layout.height = height;
  layout.chunk_size = chunk_size;
  layout.order = hilbert_order(width, height);
  for (size_t begin = 0; begin < layout.order.size(); begin += size_t(chunk_size)) {
    size_t size = std::min(size_t(chunk_size), layout.order.size() - begin);
    layout.chunks.push_back({uint32_t(begin), uint32_t(size)});
  }
  return layout;
}

std::string ChunkLayout::to_string() const {
  return fmt::format("ChunkLayout{{{}x{}, chunk_size={}, chunks={}}}", width, height, chunk_size, chunks.size());
}

std::vector<ThreadChunks> partition_chunks(const ChunkLayout& layout, int threads, uint64_t seed) {
  FRAMELESS_CHECK(threads > 0);
  std::vector<ThreadChunks> parts(static_cast<size_t>(threads));
  for (size_t c = 0; c < layout.chunks.size(); ++c) {
    ThreadChunks& p = parts[c % size_t(threads)];
    p.chunks.push_back(uint32_t(c));
    p.pixel_count += layout.chunks[c].size;
  }
  for (size_t t = 0; t < parts.size(); ++t) {
    uint64_t state = seed * 0x100000001b3ull + t;
    std::vector<uint32_t>& list = parts[t].chunks;
    for (size_t i = list.size(); i > 1; --i) std::swap(list[i - 1], list[size_t(mix(state) % i)]);  // Fisher-Yates
  }
  return parts;
}

}  // namespace frameless::engine
