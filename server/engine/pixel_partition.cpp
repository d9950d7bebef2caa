#include "engine/pixel_partition.h"

#include <fmt/format.h>

#include "engine/hilbert.h"
#include "util/check.h"
#include "util/splitmix64.h"

namespace frameless::engine {
namespace {
int square_side(int chunk_size) {
  int side = 1;
  while (side * side < chunk_size) side *= 2;
  return side * side == chunk_size ? side : 0;
}
}  // namespace

ChunkLayout ChunkLayout::make(int width, int height, int chunk_size) {
  FRAMELESS_CHECK(chunk_size > 0);
  ChunkLayout layout;
  layout.width = width;
  layout.height = height;
  layout.chunk_size = chunk_size;
  if (int side = square_side(chunk_size)) {
    // A power of four: chunks are the side x side squares of a grid laid over the image, taken
    // along a Hilbert curve over that grid, each walked by the classic Hilbert curve inside it
    // (clipped at the right and bottom edges). So every chunk is a square tile of the image,
    // exactly what the transport's tiles and caches want, for any image size.
    const int tiles_x = (width + side - 1) / side, tiles_y = (height + side - 1) / side;
    const std::vector<uint32_t> inside = hilbert_order(side, side);
    layout.order.reserve(size_t(width) * size_t(height));
    for (uint32_t tile : hilbert_order(tiles_x, tiles_y)) {
      const int x0 = int(tile % uint32_t(tiles_x)) * side, y0 = int(tile / uint32_t(tiles_x)) * side;
      const uint32_t begin = uint32_t(layout.order.size());
      for (uint32_t p : inside) {
        int x = x0 + int(p % uint32_t(side)), y = y0 + int(p / uint32_t(side));
        if (x < width && y < height) layout.order.push_back(uint32_t(y * width + x));
      }
      layout.chunks.push_back({begin, uint32_t(layout.order.size()) - begin});
    }
    return layout;
  }
  // Otherwise: runs of chunk_size consecutive pixels along the generalized curve of the image.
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
  // Round-robin along the curve, except that a thread ahead in pixels (it got a cut edge chunk
  // less) waits its turn: each chunk goes to the next thread, in turn order, among those with
  // the fewest pixels. With equal chunks this is plain round-robin; with cut ones the threads
  // still end within one chunk of each other.
  size_t turn = 0;
  for (size_t c = 0; c < layout.chunks.size(); ++c) {
    uint32_t fewest = UINT32_MAX;
    for (const ThreadChunks& p : parts) fewest = std::min(fewest, p.pixel_count);
    while (parts[turn].pixel_count != fewest) turn = (turn + 1) % parts.size();
    ThreadChunks& p = parts[turn];
    p.chunks.push_back(uint32_t(c));
    p.pixel_count += layout.chunks[c].size;
    turn = (turn + 1) % parts.size();
  }
  for (size_t t = 0; t < parts.size(); ++t) {
    SplitMix64 random(seed * 0x100000001b3ull + t);
    std::vector<uint32_t>& list = parts[t].chunks;
    for (size_t i = list.size(); i > 1; --i) std::swap(list[i - 1], list[size_t(random.next() % i)]);  // Fisher-Yates
  }
  return parts;
}

}  // namespace frameless::engine
