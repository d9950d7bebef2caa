#include "engine/view.h"

#include "util/check.h"

namespace frameless::engine {

const char* to_string(Mode mode) { return mode == Mode::frameless ? "frameless" : "sync"; }

View::View(std::shared_ptr<const Scene> scene, const ViewConfig& config, int threads)
    : scene_(std::move(scene)),
      mode_(config.mode),
      layout_(ChunkLayout::make(config.width, config.height, config.chunk_size)),
      controls_(config.camera, config.settings),
      framebuffer_(layout_, config.chunk_size) {
  FRAMELESS_CHECK(threads > 0);
  FRAMELESS_CHECK(!find_camera_problem(config.camera.spec));
  const RenderTarget target{*scene_, controls_, framebuffer_, layout_};
  if (mode_ == Mode::frameless)
    scheduler_ = std::make_unique<FramelessScheduler>(target, threads, config.seed, config.rest_when_converged);
  else
    scheduler_ = std::make_unique<SyncScheduler>(target, threads, config.camera, config.settings,
                                                 config.rest_when_converged);
}

const FramelessScheduler& View::frameless() const {
  FRAMELESS_CHECK(mode_ == Mode::frameless);
  return static_cast<const FramelessScheduler&>(*scheduler_);
}

size_t View::memory_bytes(const ViewConfig& config) {
  const size_t n = size_t(config.width) * size_t(config.height);
  // The framebuffer and the curve order for every mode; frameless threads add each pixel's
  // index, display slot, state, cached sample and warp scratch. Tile padding and chunk tables
  // are within 5%.
  size_t per_pixel = Framebuffer::kBytesPerPixel + sizeof(uint32_t);
  if (config.mode == Mode::frameless) per_pixel += FramelessScheduler::bytes_per_pixel();
  return n * per_pixel + n * per_pixel / 20 + 64 * 1024;
}

}  // namespace frameless::engine
