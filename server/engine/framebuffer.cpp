#include "engine/framebuffer.h"

#include "util/check.h"

namespace frameless::engine {

Framebuffer::Framebuffer(const ChunkLayout& layout, int chunk_size)
    : width_(layout.width), height_(layout.height), chunk_count_(layout.chunks.size()) {
  const size_t n = size_t(width_) * size_t(height_);
  slot_.resize(n);
  size_t slots = n;
  int side = 1;
  while (side * side < chunk_size) side *= 2;
  if (side * side == chunk_size && side > 1) {
    tile_side_ = side;
    tiles_x_ = (width_ + side - 1) / side;
    const int tiles_y = (height_ + side - 1) / side;
    slots = size_t(tiles_x_) * size_t(tiles_y) * size_t(side) * size_t(side);
    for (int y = 0; y < height_; ++y)
      for (int x = 0; x < width_; ++x)
        slot_[size_t(y) * size_t(width_) + size_t(x)] =
            uint32_t(((y / side) * tiles_x_ + x / side) * side * side + (y % side) * side + x % side);
  } else {
    for (size_t i = 0; i < n; ++i) slot_[i] = uint32_t(i);
  }
  for (auto& buffer : display_) buffer = std::vector<std::atomic<uint32_t>>(slots);
  chunk_version_ = std::make_unique<std::atomic<uint64_t>[]>(chunk_count_);
  chunk_newest_ = std::make_unique<std::atomic<uint32_t>[]>(chunk_count_);
  chunk_oldest_ = std::make_unique<std::atomic<uint32_t>[]>(chunk_count_);
}

void Framebuffer::publish_chunk(uint32_t chunk, uint32_t oldest_camera, uint32_t newest_camera) {
  chunk_oldest_[chunk].store(oldest_camera, std::memory_order_relaxed);
  chunk_newest_[chunk].store(newest_camera, std::memory_order_relaxed);
  chunk_version_[chunk].fetch_add(1, std::memory_order_release);
}

void Framebuffer::publish_frame(uint32_t camera) {
  front_.store(back(), std::memory_order_release);
  for (uint32_t c = 0; c < chunk_count_; ++c) publish_chunk(c, camera, camera);
  frames_completed_.fetch_add(1, std::memory_order_release);
}

std::vector<uint32_t> Framebuffer::read_image() const {
  std::vector<uint32_t> image(slot_.size());
  read_consistent([&] {
    for (int y = 0; y < height_; ++y) read_row(0, y, width_, &image[size_t(y) * size_t(width_)]);
  });
  return image;
}

void Framebuffer::read_row(int x, int y, int count, uint32_t* out) const {
  const auto& buffer = display_[front_.load(std::memory_order_acquire)];
  const size_t base = size_t(y) * size_t(width_) + size_t(x);
  for (int i = 0; i < count; ++i) out[i] = buffer[slot_[base + size_t(i)]].load(std::memory_order_relaxed);
}

void Framebuffer::read_tile(int tx, int ty, int w, int h, uint32_t* out) const {
  FRAMELESS_CHECK(tile_side_ > 0);
  const auto& buffer = display_[front_.load(std::memory_order_acquire)];
  const size_t base = size_t(ty * tiles_x_ + tx) * size_t(tile_side_) * size_t(tile_side_);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) *out++ = buffer[base + size_t(y * tile_side_ + x)].load(std::memory_order_relaxed);
}

}  // namespace frameless::engine
