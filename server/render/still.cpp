#include "render/still.h"

#include <atomic>
#include <chrono>
#include <cmath>
#include <thread>
#include <vector>

#include "util/check.h"
#include "util/progress.h"

namespace frameless {

glm::vec2 sample_position(int i, int n) {
  if (n == 1) return {0.5f, 0.5f};
  constexpr double g = 1.32471795724474602596;  // the plastic number
  double x = 0.5 + double(i) / g, y = 0.5 + double(i) / (g * g);
  return {float(x - std::floor(x)), float(y - std::floor(y))};
}

StillResult render_still(const Scene& scene, const CameraSpec& camera_spec, const StillSettings& settings) {
  FRAMELESS_CHECK(settings.width > 0 && settings.height > 0 && settings.samples_per_pixel > 0);
  const int threads = std::max(1, settings.threads);
  StillResult result;
  result.image = Image(settings.width, settings.height);
  Camera camera(camera_spec, settings.width, settings.height);
  WhittedTracer tracer(scene, settings.shadows);
  PacketTracer packets(scene, tracer);
  std::atomic<int> next_row{0};
  std::vector<RayCounts> counts(static_cast<size_t>(threads));
  const int n = settings.samples_per_pixel;
  progress::Task task("rendering", uint64_t(settings.height), "rows");
  PixelChannels* channels = settings.channels ? &result.channels : nullptr;
  if (channels) {
    const size_t pixels = size_t(settings.width) * size_t(settings.height);
    channels->radiance = Image(settings.width, settings.height);
    channels->depth.assign(pixels, HUGE_VALF);
    channels->normal.assign(pixels, glm::vec3(0.0f));
    channels->object.assign(pixels, UINT32_MAX);
  }

  auto work = [&](int thread) {
    SampleContext local;
    local.state = settings.state;
    Ray rays[kPacketSize];
    PrimarySample samples[kPacketSize];
    SampleChannels sample_channels[kPacketSize];
    StillProgress* progress = settings.progress;
    for (int y; (y = next_row.fetch_add(1, std::memory_order_relaxed)) < settings.height;) {
      if (progress && progress->cancel.load(std::memory_order_relaxed)) break;
      local.random.reseed(uint64_t(y));  // per row, so the image does not depend on the threads
      for (int x0 = 0; x0 < settings.width; x0 += packets.width()) {
        const int count = std::min(packets.width(), settings.width - x0);
        glm::vec3 sum[kPacketSize] = {}, linear[kPacketSize] = {};
        const size_t row = size_t(y) * size_t(settings.width) + size_t(x0);
        for (int i = 0; i < n; ++i) {
          glm::vec2 s = sample_position(i, n);
          for (int k = 0; k < count; ++k) rays[k] = camera.ray(float(x0 + k) + s.x, float(y) + s.y);
          packets.trace(rays, count, settings.shading, samples, local, channels ? sample_channels : nullptr);
          for (int k = 0; k < count; ++k) sum[k] += samples[k].color;
          if (!channels) continue;
          for (int k = 0; k < count; ++k) linear[k] += sample_channels[k].radiance;
          if (i == 0)  // depth, normal and object of the pixel's first sample (its centre at 1 spp)
            for (int k = 0; k < count; ++k) {
              channels->depth[row + size_t(k)] = samples[k].depth;
              channels->normal[row + size_t(k)] = sample_channels[k].normal;
              channels->object[row + size_t(k)] = samples[k].object;
            }
        }
        for (int k = 0; k < count; ++k) result.image.at(x0 + k, y) = n == 1 ? sum[k] : sum[k] / float(n);
        if (channels)
          for (int k = 0; k < count; ++k) channels->radiance.at(x0 + k, y) = linear[k] / float(n);
      }
      if (progress) progress->rows_done.fetch_add(1, std::memory_order_relaxed);
      task.add(1);
    }
    counts[size_t(thread)] = local.counts;
  };

  auto start = std::chrono::steady_clock::now();
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& t : pool) t.join();
  result.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  for (const RayCounts& c : counts) result.rays += c;
  result.cancelled = settings.progress && settings.progress->cancel.load();
  return result;
}

}  // namespace frameless
