#include "net/tiles.h"

#include <algorithm>

namespace frameless::net {

std::vector<std::vector<uint32_t>> tiles_of_chunks(const engine::ChunkLayout& layout, const TileGrid& grid) {
  std::vector<std::vector<uint32_t>> result(layout.chunks.size());
  for (size_t c = 0; c < layout.chunks.size(); ++c) {
    std::vector<uint32_t>& tiles = result[c];
    const engine::Chunk& chunk = layout.chunks[c];
    for (uint32_t i = 0; i < chunk.size; ++i) {
      uint32_t p = layout.order[chunk.begin + i];
      int x = int(p % uint32_t(layout.width)), y = int(p / uint32_t(layout.width));
      tiles.push_back(uint32_t((y / grid.tile_size) * grid.tiles_x + x / grid.tile_size));
    }
    std::sort(tiles.begin(), tiles.end());
    tiles.erase(std::unique(tiles.begin(), tiles.end()), tiles.end());
  }
  return result;
}

}  // namespace frameless::net
