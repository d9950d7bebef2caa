#pragma once
// What a View shows: the display words (RGBA8) that render threads write and readers copy
// without ever blocking them, the per-chunk versions that tell readers what changed, and the
// camera sequences each chunk's pixels reflect (the oldest and the newest: a chunk being
// re-rendered holds pixels of two cameras).
//
// Frameless mode writes buffer 0 in place. Sync mode renders into the back buffer and swaps at
// the end of a frame; a reader that copies across a swap may hold rows of two frames, so every
// read goes through read_consistent(), which copies again when a frame finished meanwhile.
//
// Pixel p lives in slot slot(p): tile by tile for square chunks (a tile is one run of memory
// for the thread writing it and for the network reading it), row-major otherwise.

#include <atomic>
#include <cstdint>
#include <memory>
#include <vector>

#include "engine/pixel_partition.h"

namespace frameless::engine {

class Framebuffer {
 public:
  Framebuffer(const ChunkLayout& layout, int chunk_size);
  Framebuffer(const Framebuffer&) = delete;
  Framebuffer& operator=(const Framebuffer&) = delete;

  int width() const { return width_; }
  int height() const { return height_; }
  size_t pixel_count() const { return slot_.size(); }
  uint32_t slot(uint32_t pixel) const { return slot_[pixel]; }

  // --- writing (render threads) ---
  // Frameless: buffer 0; sync: the back buffer, back().
  void store(int buffer, uint32_t slot, uint32_t rgba) {
    display_[buffer][slot].store(rgba, std::memory_order_relaxed);
  }
  // Buffer 0's word at slot becomes rgba if it still holds expected (a reprojected pixel never
  // overwrites one a render thread traced meanwhile).
  bool replace(uint32_t slot, uint32_t expected, uint32_t rgba) {
    return display_[0][slot].compare_exchange_strong(expected, rgba, std::memory_order_relaxed);
  }
  uint32_t load(int buffer, uint32_t slot) const { return display_[buffer][slot].load(std::memory_order_relaxed); }
  // Frameless: buffer 0's word with what was stored before it (store_release).
  uint32_t load_acquire(uint32_t slot) const { return display_[0][slot].load(std::memory_order_acquire); }
  void store_release(uint32_t slot, uint32_t rgba) { display_[0][slot].store(rgba, std::memory_order_release); }
  int back() const { return 1 - front_.load(std::memory_order_relaxed); }
  // The chunk's pixels were written, reflecting cameras oldest..newest: readers see a new version.
  void publish_chunk(uint32_t chunk, uint32_t oldest_camera, uint32_t newest_camera);
  // Sync: the back buffer is a whole frame of one camera; show it.
  void publish_frame(uint32_t camera);

  // --- reading (any thread, never blocks the writers) ---
  // Bumped (release) after the chunk's pixels were written; compare with an earlier read.
  uint64_t chunk_version(uint32_t chunk) const { return chunk_version_[chunk].load(std::memory_order_acquire); }
  uint32_t chunk_newest_camera(uint32_t chunk) const { return chunk_newest_[chunk].load(std::memory_order_relaxed); }
  uint32_t chunk_oldest_camera(uint32_t chunk) const { return chunk_oldest_[chunk].load(std::memory_order_relaxed); }
  size_t chunk_count() const { return chunk_count_; }
  uint64_t frames_completed() const { return frames_completed_.load(std::memory_order_acquire); }

  // Runs copy() (which reads through read_tile/read_row) until it read no two frames' rows.
  template <class Copy>
  void read_consistent(Copy&& copy) const {
    for (int attempt = 0; attempt < 4; ++attempt) {
      const uint64_t frame = frames_completed();
      copy();
      // As a sequence lock's reader: once a frame is finished the buffer just read becomes the
      // next frame's back buffer, so the copy is whole only if no frame finished meanwhile.
      std::atomic_thread_fence(std::memory_order_acquire);
      if (frames_completed_.load(std::memory_order_relaxed) == frame) return;
    }
  }
  // The whole image, row-major RGBA8, read consistently.
  std::vector<uint32_t> read_image() const;
  // count pixels of row y from column x, RGBA8, from the shown buffer.
  void read_row(int x, int y, int count, uint32_t* out) const;
  // With tiles of tile_size (stored_in_tiles), tile (tx, ty) row by row, w x h words.
  bool stored_in_tiles(int tile_size) const { return tile_side_ == tile_size; }
  void read_tile(int tx, int ty, int w, int h, uint32_t* out) const;

  // Bytes per pixel this allocates (both buffers, slots), for View::memory_bytes.
  static constexpr size_t kBytesPerPixel = sizeof(uint32_t) * 3;

 private:
  int width_, height_;
  std::vector<uint32_t> slot_;
  int tile_side_ = 0;  // 0: row-major
  int tiles_x_ = 0;
  std::vector<std::atomic<uint32_t>> display_[2];
  std::atomic<int> front_{0};
  size_t chunk_count_;
  std::unique_ptr<std::atomic<uint64_t>[]> chunk_version_;
  std::unique_ptr<std::atomic<uint32_t>[]> chunk_newest_, chunk_oldest_;
  std::atomic<uint64_t> frames_completed_{0};
};

}  // namespace frameless::engine
