#include <fmt/format.h>

#include <memory>
#include <thread>

#include "bench/bench.h"
#include "bench/memory_latency.h"
#include "cmd/commands.h"
#include "cmd/scene_argument.h"
#include "util/progress.h"

namespace frameless::cmd {
namespace {

struct BenchArguments {
  std::string scene;
  std::string mode = "frameless";
  std::string shading = "full";
  int threads = 0;
  double seconds = 5.0;
  int width = 512;
  int height = 512;
  float alpha = 1.0f;
  bool jitter = false;
  bool json = false;
  bool memory_latency = false;
  SceneOverrides overrides;
};

void print_table(const nlohmann::json& j) {
  fmt::print("scene {} ({} primitives), {} mode, {} shading, {} shadows, {} threads, {}x{}, {:.2f} s\n",
             j["scene"].get<std::string>(), j["primitives"].get<uint64_t>(), j["mode"].get<std::string>(),
             j["shading"].get<std::string>(), j["shadow_method"].get<std::string>(), j["threads"].get<int>(),
             j["width"].get<int>(), j["height"].get<int>(), j["seconds"].get<double>());
  fmt::print("  pixels/s              {:12.0f}\n", j["pixels_per_s"].get<double>());
  fmt::print("  rays/s                {:12.0f}  (primary {:.0f}, shadow {:.0f}, secondary {:.0f})\n",
             j["rays_per_s"].get<double>(), j["rays_per_s_split"]["primary"].get<double>(),
             j["rays_per_s_split"]["shadow"].get<double>(), j["rays_per_s_split"]["secondary"].get<double>());
  const nlohmann::json& m = j["machine"];
  fmt::print("  on {}: Embree {} (this CPU runs up to {}), packets of {} ({})\n", m["cpu"].get<std::string>(),
             m["isa"].get<std::string>(), m["cpu_isas"].back().get<std::string>(), m["packet_width"].get<int>(),
             m["packet_width_source"].get<std::string>());
  std::string by_width;
  for (const auto& [w, rate] : j["raw_primary_packet_rays_per_s_by_width"].items())
    by_width += fmt::format("{}{}: {:.0f}", by_width.empty() ? "" : ", ", w, rate.get<double>());
  fmt::print("  raw primary rays/s    {:12.0f}  (rtcIntersect1; packets of {})\n", j["raw_primary_rays_per_s"].get<double>(),
             by_width);
  fmt::print("  pixels per raw packet ray {:8.3f}  (the packet loop at its fastest, {} wide)\n",
             j["pixels_per_raw_packet_ray"].get<double>(), j["raw_primary_packet_width"].get<int>());
  std::string slices;
  for (const auto& slice : j["slices"]) slices += fmt::format(" {:.3f}", slice["pixels_per_raw_primary_ray"].get<double>());
  std::string runs;
  for (const auto& r : j["raw_primary_rays_per_s_runs"]) runs += fmt::format(" {:.0f}", r.get<double>());
  fmt::print("  raw rays/s, each run {}\n", runs);
  fmt::print("  per slice            {}  (pixels per raw ray around it)\n", slices);
  fmt::print("  pixels per raw ray    {:12.3f}  (the median slice's)\n", j["pixels_per_raw_primary_ray"].get<double>());
  if (j.contains("frames_per_s"))
    fmt::print("  frames/s              {:12.2f}  (dispatch and barrier overhead {:.2f}%)\n",
               j["frames_per_s"].get<double>(), 100.0 * j["dispatch_overhead"].get<double>());
  fmt::print("  pixels per thread     {}\n", j["thread_pixels"].dump());
}

// The memory latency from 1 MiB to 512 MiB: no scene, no engine.
int run_memory_latency(bool json) {
  std::vector<size_t> sizes;
  for (size_t mib : {1, 2, 4, 8, 16, 32, 64, 128, 512}) sizes.push_back(mib << 20);
  const std::vector<bench::MemoryLatency> figures = bench::measure_memory_latency(sizes);
  if (json) {
    nlohmann::json j = nlohmann::json::array();
    for (const bench::MemoryLatency& f : figures) j.push_back({{"bytes", f.bytes}, {"ns_per_load", f.ns_per_load}});
    fmt::print("{}\n", nlohmann::json{{"memory_latency", j}}.dump());
  } else {
    fmt::print("dependent loads around a random cycle of 64-byte lines (4 KiB pages)\n");
    for (const bench::MemoryLatency& f : figures)
      fmt::print("  {:5} MiB  {:7.1f} ns a load\n", f.bytes >> 20, f.ns_per_load);
  }
  return 0;
}

int run_bench_command(const BenchArguments& a) {
  if (a.memory_latency) return run_memory_latency(a.json);
  std::shared_ptr<const Scene> scene = [&] {
    progress::Display display;  // a large scene's load and build
    return std::make_shared<Scene>(load_scene_argument(a.scene, a.overrides));
  }();
  bench::BenchOptions o;
  o.mode = a.mode == "sync" ? engine::Mode::sync : engine::Mode::frameless;
  o.shading = a.shading == "eyelight" ? Shading::eyelight : Shading::full;
  o.threads = resolve_threads(a.threads);
  o.seconds = a.seconds;
  o.width = a.width;
  o.height = a.height;
  o.blend_alpha = a.alpha;
  o.jitter = a.jitter;
  nlohmann::json j = bench::run_bench(scene, o);
  if (a.json) fmt::print("{}\n", j.dump());
  else print_table(j);
  return 0;
}

}  // namespace

Action add_bench_command(CLI::App& app) {
  auto a = std::make_shared<BenchArguments>();
  CLI::App* c = app.add_subcommand("bench", "Measure the render engines' throughput against a raw Embree ray loop");
  add_scene_argument(c, a->scene);
  c->add_option("--mode", a->mode, "frameless or sync")->check(CLI::IsMember({"frameless", "sync"}));
  add_threads_option(c, a->threads);
  c->add_option("--seconds", a->seconds, "How long to measure the engine")->check(CLI::Range(0.1, 3600.0));
  c->add_option("--width", a->width, "Image width")->check(CLI::Range(1, 16384));
  c->add_option("--height", a->height, "Image height")->check(CLI::Range(1, 16384));
  c->add_option("--shading", a->shading, "eyelight (one primary ray, |n.v|) or full (the Whitted tracer)")
      ->check(CLI::IsMember({"eyelight", "full"}));
  c->add_option("--alpha", a->alpha, "Frameless blend alpha in (0, 1]")->check(CLI::Range(0.001f, 1.0f));
  c->add_flag("--jitter", a->jitter, "Frameless jittered anti-aliasing");
  add_shadow_options(c, a->overrides);
  c->add_flag("--json", a->json, "Print one JSON object instead of a table");
  CLI::Option* memory = c->add_flag("--memory-latency", a->memory_latency,
                                    "Measure this machine's memory latency from 1 to 512 MiB instead (no scene): "
                                    "where its caches end");
  // It measures no scene or engine: a scene or engine option beside it is a mistake, not ignored.
  for (CLI::Option* option : c->get_options())
    if (option != memory && option->get_name() != "--json" && option->get_name() != "--help") memory->excludes(option);
  return [c, a] { return c->parsed() ? run_bench_command(*a) : -1; };
}

}  // namespace frameless::cmd
