#include "bench/bench.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "embree/ray_fields.h"
#include "engine/engine.h"

namespace frameless::bench {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

}  // namespace

double raw_primary_rays_per_s(const Scene& scene, int width, int height, int threads, double seconds, bool packets) {
  Camera camera(scene.camera, width, height);
  std::atomic<uint64_t> total_rays{0};
  std::atomic<uint64_t> hits{0};  // consumed, so the loop cannot be optimized away
  std::atomic<bool> stop{false};
  std::atomic<int64_t> next_row{0};

  auto work = [&] {
    TraceContext trace_context;
    RTCIntersectContext& context = trace_context.rtc;
    if (packets) context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    uint64_t rays = 0, local_hits = 0;
    while (!stop.load(std::memory_order_relaxed)) {
      int y = int(next_row.fetch_add(1, std::memory_order_relaxed) % height);
      for (int x0 = 0; x0 < width; x0 += 8) {
        int count = std::min(8, width - x0);
        if (packets) {
          alignas(32) int valid[8];
          RTCRayHit8 rh;
          for (int k = 0; k < 8; ++k) {
            Ray r = camera.ray(float(x0 + std::min(k, count - 1)) + 0.5f, float(y) + 0.5f);
            valid[k] = k < count ? -1 : 0;
            embree::set_hit_lane(rh, k, r.origin, r.direction, 0.0f, HUGE_VALF);
          }
          rtcIntersect8(valid, scene.rtc(), &context, &rh);
          for (int k = 0; k < count; ++k) local_hits += rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID;
        } else {
          for (int k = 0; k < count; ++k) {
            Ray r = camera.ray(float(x0 + k) + 0.5f, float(y) + 0.5f);
            RTCRayHit rh = embree::single_ray_hit(r.origin, r.direction, 0.0f, HUGE_VALF);
            rtcIntersect1(scene.rtc(), &context, &rh);
            local_hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
          }
        }
        rays += uint64_t(count);
      }
    }
    total_rays.fetch_add(rays);
    hits.fetch_add(local_hits);
  };

  auto start = Clock::now();
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) pool.emplace_back(work);
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop.store(true);
  for (std::thread& t : pool) t.join();
  double elapsed = seconds_since(start);
  return hits.load() <= total_rays.load() ? double(total_rays.load()) / elapsed : 0.0;
}

nlohmann::json run_bench(std::shared_ptr<const Scene> scene, const BenchOptions& o) {
  // The engine's window in slices, the raw loop (the ceiling, on idle threads) before the first
  // and after each: this machine's speed drifts and dips (other tenants), so each slice is set
  // against the raw rate around it and the ratio reported is the median slice's; a dip within
  // one slice moves one ratio, not the figure. A fraction of the engine's time is plenty for a
  // steady raw rate.
  constexpr int kSlices = 4;
  const double raw_seconds = std::clamp(o.seconds / 16.0, 0.05, 0.5);
  auto raw = [&](bool packets) {
    return raw_primary_rays_per_s(*scene, o.width, o.height, o.threads, raw_seconds, packets);
  };
  std::vector<double> raw_single{raw(false)}, raw_packets{raw(true)};

  engine::Engine pool(o.threads);
  engine::ViewConfig config;
  config.rest_when_converged = false;  // the threads' speed, not a still picture's cost
  config.mode = o.mode;
  config.width = o.width;
  config.height = o.height;
  config.settings.shading = o.shading;
  config.settings.blend_alpha = o.blend_alpha;
  config.settings.jitter = o.jitter;
  config.camera = {scene->camera, 0};
  engine::ViewStats total;
  total.thread_pixels.assign(size_t(o.threads), 0);
  double elapsed = 0.0;
  nlohmann::json slices = nlohmann::json::array();
  std::vector<double> ratios;
  for (int k = 0; k < kSlices; ++k) {
    auto view = pool.create_view(scene, config);
    // Warm up (first touches of the buffers, Embree's lazy setup), then measure a window.
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    engine::ViewStats before = view->stats();
    auto start = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(o.seconds / kSlices));
    engine::ViewStats after = view->stats();
    const double seconds = seconds_since(start);
    pool.remove_view(view);
    raw_single.push_back(raw(false));
    raw_packets.push_back(raw(true));
    elapsed += seconds;
    total.pixels += after.pixels - before.pixels;
    total.rays.primary += after.rays.primary - before.rays.primary;
    total.rays.shadow += after.rays.shadow - before.rays.shadow;
    total.rays.secondary += after.rays.secondary - before.rays.secondary;
    total.frames += after.frames - before.frames;
    total.busy_seconds += after.busy_seconds - before.busy_seconds;
    for (size_t t = 0; t < after.thread_pixels.size() && t < total.thread_pixels.size(); ++t)
      total.thread_pixels[t] += after.thread_pixels[t] - before.thread_pixels[t];
    const double pixels_per_s = double(after.pixels - before.pixels) / seconds;
    const double around = 0.5 * (raw_single[size_t(k)] + raw_single[size_t(k) + 1]);
    ratios.push_back(pixels_per_s / around);
    slices.push_back({{"seconds", seconds},
                      {"pixels_per_s", pixels_per_s},
                      {"raw_primary_rays_per_s", around},
                      {"pixels_per_raw_primary_ray", ratios.back()}});
  }
  auto mean = [](const std::vector<double>& v) {
    double sum = 0.0;
    for (double x : v) sum += x;
    return sum / double(v.size());
  };
  std::vector<double> sorted = ratios;
  std::sort(sorted.begin(), sorted.end());
  const double median_ratio = 0.5 * (sorted[kSlices / 2 - 1] + sorted[kSlices / 2]);

  auto rate = [&](uint64_t n) { return double(n) / elapsed; };
  const uint64_t rays = total.rays.total();
  nlohmann::json j = {
      {"scene", scene->name},
      {"shadow_method", to_string(scene->shadows.method)},
      {"primitives", scene->primitive_count()},
      {"mode", engine::to_string(o.mode)},
      {"threads", o.threads},
      {"width", o.width},
      {"height", o.height},
      {"shading", to_string(o.shading)},
      {"blend_alpha", o.blend_alpha},
      {"jitter", o.jitter},
      {"seconds", elapsed},
      {"pixels_per_s", rate(total.pixels)},
      {"rays_per_s", rate(rays)},
      {"rays_per_s_split",
       {{"primary", rate(total.rays.primary)},
        {"shadow", rate(total.rays.shadow)},
        {"secondary", rate(total.rays.secondary)}}},
      {"thread_pixels", total.thread_pixels},
      {"raw_primary_rays_per_s", mean(raw_single)},
      {"raw_primary_packet_rays_per_s", mean(raw_packets)},
      {"raw_primary_rays_per_s_runs", raw_single},
      {"slices", slices},
      {"pixels_per_raw_primary_ray", median_ratio},
  };
  if (o.mode == engine::Mode::sync) {
    j["frames_per_s"] = double(total.frames) / elapsed;
    j["frames"] = total.frames;
    // Time not spent tracing inside jobs: taking jobs, waiting at the frame's end, swapping.
    j["dispatch_overhead"] = 1.0 - total.busy_seconds / (double(o.threads) * elapsed);
  }
  return j;
}

}  // namespace frameless::bench
