#pragma once
// `frameless bench`: the engines' throughput on a scene, beside the ceiling a plain Embree
// primary-ray loop reaches on the same scene, camera and resolution in the same run.

#include <nlohmann/json.hpp>
#include <string>

#include "engine/view.h"
#include "scene/scene.h"

namespace frameless::bench {

struct BenchOptions {
  engine::Mode mode = engine::Mode::frameless;
  int threads = 1;
  double seconds = 5.0;
  int width = 512;
  int height = 512;
  Shading shading = Shading::full;
  float blend_alpha = 1.0f;
  bool jitter = false;
};

// Runs the engine in four slices of `seconds` with the raw primary-ray loop before, between and
// after them (pixels per raw ray: the median slice's, each against the raw rate around it), and
// returns the figures as one JSON object.
nlohmann::json run_bench(std::shared_ptr<const Scene> scene, const BenchOptions& options);

// The plain Embree loop: every pixel's primary ray through rtcIntersect1 (packet 1), or
// rtcIntersectN with the coherent flag over blocks of N = packet pixels (4, 8 or 16: 2 x 2,
// 4 x 2, 4 x 4), rows shared by `threads` threads, for about `seconds`. Returns rays per second.
double raw_primary_rays_per_s(const Scene& scene, int width, int height, int threads, double seconds, int packet);

// What the figures were measured on: the CPU's model, the ISAs it runs, Embree's ISA in use and
// the packet width chosen (with the probe's figures), for bench JSON, /metrics and logs.
nlohmann::json machine_json();

}  // namespace frameless::bench
