#include "bench/bench.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <thread>
#include <vector>

#include "embree/isa.h"
#include "embree/packet_width.h"
#include "embree/ray_fields.h"
#include "embree/ray_packet.h"
#include "engine/engine.h"

namespace frameless::bench {
namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

}  // namespace

namespace {

// One thread's share of the raw loop: block rows of the image (embree::PacketBlock<N>) in packets
// of N, until `stop`.
template <int N>
void raw_packet_rows(const Scene& scene, const Camera& camera, int width, int height, std::atomic<bool>& stop,
                     std::atomic<int64_t>& next_row, uint64_t& rays, uint64_t& hits) {
  constexpr int bw = embree::PacketBlock<N>::width, bh = embree::PacketBlock<N>::height;
  TraceContext trace_context;
  trace_context.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  const int rows = (height + bh - 1) / bh;
  while (!stop.load(std::memory_order_relaxed)) {
    const int y0 = int(next_row.fetch_add(1, std::memory_order_relaxed) % rows) * bh;
    for (int x0 = 0; x0 < width; x0 += bw) {
      embree::HitPacket<N> packet;
      int count = 0;
      for (int i = 0; i < N; ++i) {
        const int x = x0 + i % bw, y = y0 + i / bw;
        if (x >= width || y >= height) continue;
        const Ray r = camera.ray(float(x) + 0.5f, float(y) + 0.5f);
        packet.set(i, r.origin, r.direction, 0.0f, HUGE_VALF);
        ++count;
      }
      packet.intersect(scene.rtc(), &trace_context.rtc);
      for (int i = 0; i < N; ++i) hits += packet.active(i) && packet.hit(i);
      rays += uint64_t(count);
    }
  }
}

}  // namespace

double raw_primary_rays_per_s(const Scene& scene, int width, int height, int threads, double seconds, int packet) {
  Camera camera(scene.camera, width, height);
  std::atomic<uint64_t> total_rays{0};
  std::atomic<uint64_t> hits{0};  // consumed, so the loop cannot be optimized away
  std::atomic<bool> stop{false};
  std::atomic<int64_t> next_row{0};

  auto work = [&] {
    uint64_t rays = 0, local_hits = 0;
    if (packet > 1) {
      embree::with_packet_width(packet, [&]<int N>() {
        raw_packet_rows<N>(scene, camera, width, height, stop, next_row, rays, local_hits);
      });
    } else {
      TraceContext trace_context;
      while (!stop.load(std::memory_order_relaxed)) {
        const int y = int(next_row.fetch_add(1, std::memory_order_relaxed) % height);
        for (int x = 0; x < width; ++x) {
          Ray r = camera.ray(float(x) + 0.5f, float(y) + 0.5f);
          RTCRayHit rh = embree::single_ray_hit(r.origin, r.direction, 0.0f, HUGE_VALF);
          rtcIntersect1(scene.rtc(), &trace_context.rtc, &rh);
          local_hits += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID;
        }
        rays += uint64_t(width);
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

nlohmann::json machine_json() {
  const embree::PacketWidthChoice& choice = embree::packet_width_choice();
  nlohmann::json measured = nlohmann::json::object();
  for (auto [w, rate] : choice.measured) measured[std::to_string(w)] = rate * 1e6;
  std::vector<std::string> isas;
  for (embree::Isa isa : embree::cpu_isas()) isas.push_back(embree::to_string(isa));
  return {{"cpu", embree::cpu_model()},
          {"cpu_isas", isas},
          {"isa", embree::to_string(embree::isa_in_use())},
          {"embree_config", embree::device_config()},
          {"packet_width", choice.width},
          {"packet_width_source", choice.source},
          {"native_packet_widths", choice.native},
          {"packet_width_probe_rays_per_s", measured}};
}

nlohmann::json run_bench(std::shared_ptr<const Scene> scene, const BenchOptions& o) {
  // The engine's window in slices, the raw loop (the ceiling, on idle threads) before the first
  // and after each: this machine's speed drifts and dips (other tenants), so each slice is set
  // against the raw rate around it and the ratio reported is the median slice's; a dip within
  // one slice moves one ratio, not the figure. A fraction of the engine's time is plenty for a
  // steady raw rate.
  constexpr int kSlices = 4;
  // At least 0.1 s: a shorter window counts the threads' start and reads the ceiling low (a
  // 1-second bench's 0.06 s windows read the bunny's packet loop at 36 M rays/s against 42-43).
  const double raw_seconds = std::clamp(o.seconds / 16.0, 0.1, 0.5);
  auto raw = [&](int packet) { return raw_primary_rays_per_s(*scene, o.width, o.height, o.threads, raw_seconds, packet); };
  // The packet loop at every width, so the figure set against the engine is the loop at its
  // fastest for this ISA, whatever width the engine chose.
  constexpr int kWidths[3] = {4, 8, 16};
  std::vector<double> raw_single;
  std::vector<double> raw_by_width[3];
  auto best_so_far = [&] {
    int best = 0;
    for (int k = 1; k < 3; ++k)
      if (raw_by_width[k].back() > raw_by_width[best].back()) best = k;
    return best;
  };
  // Every width before the first slice and after the last; between slices the fastest so far
  // (the ratio per slice is against the single-ray loop, which runs each time).
  auto measure_raw = [&](bool every_width) {
    raw_single.push_back(raw(1));
    const int best = every_width ? -1 : best_so_far();
    for (int k = 0; k < 3; ++k)
      if (every_width || k == best) raw_by_width[k].push_back(raw(kWidths[k]));
  };
  measure_raw(true);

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
    measure_raw(k == kSlices - 1);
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
  int fastest = 0;
  for (int k = 1; k < 3; ++k)
    if (mean(raw_by_width[k]) > mean(raw_by_width[fastest])) fastest = k;
  nlohmann::json packet_rates = nlohmann::json::object();
  for (int k = 0; k < 3; ++k) packet_rates[std::to_string(kWidths[k])] = mean(raw_by_width[k]);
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
      {"raw_primary_packet_rays_per_s", mean(raw_by_width[fastest])},
      {"raw_primary_packet_width", kWidths[fastest]},
      {"raw_primary_packet_rays_per_s_by_width", packet_rates},
      {"pixels_per_raw_packet_ray", rate(total.pixels) / mean(raw_by_width[fastest])},
      {"raw_primary_rays_per_s_runs", raw_single},
      {"slices", slices},
      {"pixels_per_raw_primary_ray", median_ratio},
  };
  j["machine"] = machine_json();
  if (o.mode == engine::Mode::sync) {
    j["frames_per_s"] = double(total.frames) / elapsed;
    j["frames"] = total.frames;
    // Time not spent tracing inside jobs: taking jobs, waiting at the frame's end, swapping.
    j["dispatch_overhead"] = 1.0 - total.busy_seconds / (double(o.threads) * elapsed);
  }
  return j;
}

}  // namespace frameless::bench
