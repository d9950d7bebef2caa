#include "engine/view.h"

#include "util/check.h"

namespace frameless::engine {

namespace {
bool is_power_of_4(int n) {
  while (n > 1 && n % 4 == 0) n /= 4;
  return n == 1;
}
}  // namespace

const char* to_string(Mode mode) { return mode == Mode::frameless ? "frameless" : "sync"; }

View::View(std::shared_ptr<const Scene> scene, const ViewConfig& config, int threads, int first_local, int local_count)
    : scene_(std::move(scene)),
      config_(config),
      mode_(config.mode),
      layout_(ChunkLayout::make(config.width, config.height, config.chunk_size)),
      controls_(config.camera, config.settings, config.clock_start),
      framebuffer_(layout_, config.chunk_size) {
  FRAMELESS_CHECK(threads > 0);
  FRAMELESS_CHECK(!find_camera_problem(config.camera.spec));
  const RenderTarget target{*scene_, controls_, framebuffer_, layout_};
  if (mode_ == Mode::frameless)
    scheduler_ = std::make_unique<FramelessScheduler>(target, threads, config.seed, config.rest_when_converged,
                                                      first_local, local_count < 0 ? threads : local_count,
                                                      config.reshuffle_each_pass,
                                                      config.coarse_while_moving && is_power_of_4(config.chunk_size));
  else
    scheduler_ = std::make_unique<SyncScheduler>(target, threads, config.camera, config.settings,
                                                 config.rest_when_converged, config.sync_cluster);
}

ViewStats View::stats() const {
  ViewStats s = scheduler_->stats();
  s.pixels += remote_pixels_.load(std::memory_order_relaxed);
  s.rays.primary += remote_primary_.load(std::memory_order_relaxed);
  s.rays.shadow += remote_shadow_.load(std::memory_order_relaxed);
  s.rays.secondary += remote_secondary_.load(std::memory_order_relaxed);
  return s;
}

void View::add_remote_work(uint64_t pixels, const RayCounts& rays) {
  remote_pixels_.fetch_add(pixels, std::memory_order_relaxed);
  remote_primary_.fetch_add(rays.primary, std::memory_order_relaxed);
  remote_shadow_.fetch_add(rays.shadow, std::memory_order_relaxed);
  remote_secondary_.fetch_add(rays.secondary, std::memory_order_relaxed);
}

void View::store_remote_pixel(uint32_t pixel, uint32_t display, glm::vec3 point, uint32_t kind, uint32_t sample,
                              uint32_t camera_version) {
  FRAMELESS_CHECK(mode_ == Mode::frameless && pixel < framebuffer_.pixel_count());
  static_cast<FramelessScheduler&>(*scheduler_).store_remote_sample(pixel, point, kind, sample, camera_version);
  framebuffer_.store_release(framebuffer_.slot(pixel), display);  // after the sample, as a render thread does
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
