#pragma once
// The frameless mode's static pixel distribution (section 2.2): the Hilbert curve cut into
// chunks of consecutive pixels, chunks dealt to threads round-robin along the curve, and each
// thread's chunks permuted randomly so updates do not sweep visibly along the curve.

#include <cstdint>
#include <string>
#include <vector>

namespace frameless::engine {

struct Chunk {
  uint32_t begin = 0;  // into ChunkLayout::order
  uint32_t size = 0;
};

// The chunks of an image along a Hilbert curve. With chunk_size = 4^k (the default 256) every
// chunk is a 2^k x 2^k square tile of the image (cut at the right and bottom edges), the tiles
// taken along a generalized Hilbert curve over the tile grid; this is the bounding power-of-two
// curve of each tile with pixels outside the image skipped. Any other chunk_size cuts the
// image's generalized curve into runs of chunk_size pixels (the last possibly shorter).
struct ChunkLayout {
  int width = 0;
  int height = 0;
  int chunk_size = 0;
  std::vector<uint32_t> order;  // pixel indices (y * width + x) in curve order
  std::vector<Chunk> chunks;

  static ChunkLayout make(int width, int height, int chunk_size);
  std::string to_string() const;
};

// Which chunks each thread owns, in the order it visits them.
struct ThreadChunks {
  std::vector<uint32_t> chunks;  // chunk indices, permuted
  uint32_t pixel_count = 0;
};

// Deals the chunks round-robin along the curve (chunk i to thread i % threads while chunks are
// equal; a thread that is a cut edge chunk ahead skips its turn, so pixel counts stay within
// one chunk), then shuffles each thread's list with a generator seeded by (seed, thread), so
// the same seed gives the same permutation.
std::vector<ThreadChunks> partition_chunks(const ChunkLayout& layout, int threads, uint64_t seed);

}  // namespace frameless::engine
