#pragma once
// The transport's view of an image: tile_size x tile_size squares in row-major order (the last
// column and row cut to the image), and which tiles each render chunk touches, so that the
// render side's per-chunk versions say which tiles a delta must carry.

#include <cstdint>
#include <vector>

#include "engine/pixel_partition.h"

namespace frameless::net {

inline constexpr int kTileSize = 16;

struct TileGrid {
  int width = 0, height = 0, tile_size = kTileSize;
  int tiles_x = 0, tiles_y = 0;

  TileGrid() = default;
  TileGrid(int w, int h, int tile = kTileSize)
      : width(w), height(h), tile_size(tile), tiles_x((w + tile - 1) / tile), tiles_y((h + tile - 1) / tile) {}
  int count() const { return tiles_x * tiles_y; }
  int x0(int tile) const { return (tile % tiles_x) * tile_size; }
  int y0(int tile) const { return (tile / tiles_x) * tile_size; }
  int tile_width(int tile) const { return std::min(tile_size, width - x0(tile)); }
  int tile_height(int tile) const { return std::min(tile_size, height - y0(tile)); }
};

// For every chunk of the layout, the tiles its pixels fall in (ascending).
std::vector<std::vector<uint32_t>> tiles_of_chunks(const engine::ChunkLayout& layout, const TileGrid& grid);

}  // namespace frameless::net
