#include "scene/crack_spheres.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <glm/common.hpp>
#include <numbers>
#include <thread>

#include "util/check.h"
#include "util/progress.h"
#include "util/splitmix64.h"

namespace frameless {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;
constexpr float kRadiusOfSpacing = 0.45f;  // particles nearly touch, as a solid sampled
constexpr float kJitterOfSpacing = 0.12f;  // each lattice point moves up to this, per axis

}  // namespace

uint64_t CrackSpheres::count() const {
  uint64_t n = 0;
  for (const Run& run : runs) n += run.spheres.size();
  return n;
}

float crack_front_x(const CrackRecipe& r, float z) {
  const glm::vec3 extent = r.upper - r.lower;
  const float middle = 0.5f * (r.lower.z + r.upper.z);
  // A thumbnail front: ahead in the middle of the block, behind at its faces.
  const float bow = extent.z > 0.0f ? std::cos(kPi * (z - middle) / extent.z) : 1.0f;
  return r.lower.x + extent.x * (r.tip + 0.08f * (bow - 0.5f));
}

float crack_half_opening(const CrackRecipe& r, float x, float z) {
  const float front = crack_front_x(r, z);
  if (x >= front) return 0.0f;
  const float behind = std::max(front - r.lower.x, 1e-20f);
  return 0.5f * r.opening * (r.upper.y - r.lower.y) * std::sqrt((front - x) / behind);
}

glm::ivec3 crack_lattice(const CrackRecipe& r) {
  const glm::vec3 extent = r.upper - r.lower;
  const double h = std::cbrt(double(extent.x) * extent.y * extent.z / double(r.count));
  glm::ivec3 lattice;
  for (int a = 0; a < 3; ++a) lattice[a] = int(std::clamp(std::lround(extent[a] / h), 1l, 1l << 20));
  return lattice;
}

CrackSpheres generate_crack_spheres(const CrackRecipe& r, int threads) {
  FRAMELESS_CHECK(r.count >= 1 && r.bins >= 1 && r.bins <= CrackSpheres::kMaxBins);
  const glm::vec3 extent = r.upper - r.lower;
  FRAMELESS_CHECK(extent.x > 0.0f && extent.y > 0.0f && extent.z > 0.0f);
  CrackSpheres out;
  out.lattice = crack_lattice(r);
  const glm::vec3 step = extent / glm::vec3(out.lattice);
  out.spacing = std::min({step.x, step.y, step.z});
  const float radius = kRadiusOfSpacing * out.spacing;
  const float middle_y = 0.5f * (r.lower.y + r.upper.y);
  // Displacement decays away from the crack plane over a tenth of the block's height.
  const float decay = 0.1f * extent.y;
  // Stress bins, log-spaced in the near-tip stress K / sqrt(2 pi r) f(theta), r in block heights:
  // from r = 0.5 (bin 0 and below) to r = 0.02 (the last bin and above), whatever the count.
  const float stress_low = 1.0f / std::sqrt(2.0f * kPi * 0.5f), stress_high = 1.0f / std::sqrt(2.0f * kPi * 0.02f);
  const float log_range = std::log(stress_high / stress_low);
  // Bin k >= 1 starts at stress_low exp(k log_range / bins): a particle's bin is the count of
  // thresholds below its stress (no logarithm per particle).
  std::vector<float> thresholds;
  for (int k = 1; k < r.bins; ++k) thresholds.push_back(stress_low * std::exp(float(k) * log_range / float(r.bins)));
  const uint64_t total = uint64_t(out.lattice.x) * uint64_t(out.lattice.y) * uint64_t(out.lattice.z);
  progress::Task task("generating the crack's particles", total, "spheres");
  std::atomic<uint64_t> done{0};
  // Bricks of 8^3 lattice points, each from its own seed, so the spheres do not depend on how
  // many threads made them. A run is a fixed range of brick layers (8 z-layers each), whose
  // sphere count is known before it is made: each thread writes its runs in place, once.
  constexpr int kBrick = 8;
  const glm::ivec3 bricks = (out.lattice + kBrick - 1) / kBrick;
  const int runs = std::min(CrackSpheres::kMaxRuns, bricks.z);
  auto brick_z_begin = [&](int run) { return bricks.z * run / runs; };
  auto points_in = [&](int run) {
    return size_t(out.lattice.x) * size_t(out.lattice.y) *
           size_t(std::min(brick_z_begin(run + 1) * kBrick, out.lattice.z) - brick_z_begin(run) * kBrick);
  };
  out.runs.resize(size_t(runs));
  // Reserved here, not in the workers: running out of memory throws on this thread (one line
  // for the user), and the workers' writes never reallocate.
  for (int run = 0; run < runs; ++run) {
    out.runs[size_t(run)].spheres.reserve(points_in(run));
    out.runs[size_t(run)].bins.reserve(points_in(run));
  }
  auto make_run = [&](int run) {
    CrackSpheres::Run& o = out.runs[size_t(run)];
    for (int bz = brick_z_begin(run); bz < brick_z_begin(run + 1); ++bz) {
      uint64_t made = 0;
      for (int by = 0; by < bricks.y; ++by)
        for (int bx = 0; bx < bricks.x; ++bx) {
          const uint64_t brick = (uint64_t(bz) * uint64_t(bricks.y) + uint64_t(by)) * uint64_t(bricks.x) + uint64_t(bx);
          SplitMix64 rng(r.seed ^ (brick + 1) * 0x9E3779B97F4A7C15ull);
          const glm::ivec3 lo = glm::ivec3(bx, by, bz) * kBrick, hi = glm::min(lo + kBrick, out.lattice);
          // The brick's points in lattice order (the order of its random numbers), then stored
          // by 2x2x2 blocks (below).
          glm::vec4 brick_spheres[kBrick * kBrick * kBrick];
          uint8_t brick_bins[kBrick * kBrick * kBrick];
          int in_brick = 0;
          for (int iz = lo.z; iz < hi.z; ++iz) {
            const float front = crack_front_x(r, r.lower.z + (float(iz) + 0.5f) * step.z);
            for (int iy = lo.y; iy < hi.y; ++iy)
              for (int ix = lo.x; ix < hi.x; ++ix, ++made) {
                glm::vec3 p = r.lower + (glm::vec3(float(ix), float(iy), float(iz)) + 0.5f) * step;
                p += kJitterOfSpacing * out.spacing *
                     glm::vec3(2 * rng.uniform() - 1, 2 * rng.uniform() - 1, 2 * rng.uniform() - 1);
                // Stress from where the particle sits in the uncut block, relative to the front.
                const float dx = p.x - front, dy = p.y - middle_y;
                const float length = std::sqrt(dx * dx + dy * dy);
                const float distance = std::max(length, out.spacing) / extent.y;
                // The angle theta around the front from its cosine, by the half-angle identities
                // (theta in (-pi, pi]: cos(theta/2) >= 0, sin(theta/2) has the sign of dy):
                // no atan2, cos or sin per particle.
                const float cos_theta = length > 0.0f ? dx / length : 1.0f;
                const float cos_half = std::sqrt(std::max(0.0f, 0.5f * (1.0f + cos_theta)));
                const float sin_half = std::copysign(std::sqrt(std::max(0.0f, 0.5f * (1.0f - cos_theta))), dy);
                const float sin_three_halves = sin_half * (3.0f - 4.0f * sin_half * sin_half);
                const float shape = cos_half * (1.0f + sin_half * sin_three_halves);
                const float stress = shape / std::sqrt(2.0f * kPi * distance);
                int bin = 0;
                for (float threshold : thresholds) bin += stress >= threshold;
                // The faces open: material moves away from the plane, most at the plane itself.
                const float opening = crack_half_opening(r, p.x, p.z);
                if (opening > 0.0f)
                  p.y += (dy >= 0.0f ? 1.0f : -1.0f) * opening * std::exp(-std::abs(dy) / decay);
                brick_spheres[in_brick] = glm::vec4(p, radius);
                brick_bins[in_brick++] = uint8_t(bin);
              }
          }
          // Block by block, each block's points in a row: every eight spheres of a brick are
          // then one 2x2x2 block (the BVH's leaf, SphereGroups), except at the lattice's
          // edges, where blocks are cut. A brick's count stays a multiple of eight but in the
          // lattice's last corner, so the eights of the next brick start where a block does.
          const glm::ivec3 n = hi - lo;
          for (int z2 = 0; z2 < n.z; z2 += 2)
            for (int y2 = 0; y2 < n.y; y2 += 2)
              for (int x2 = 0; x2 < n.x; x2 += 2)
                for (int z = z2; z < std::min(z2 + 2, n.z); ++z)
                  for (int y = y2; y < std::min(y2 + 2, n.y); ++y)
                    for (int x = x2; x < std::min(x2 + 2, n.x); ++x) {
                      const int at = (z * n.y + y) * n.x + x;
                      o.spheres.push_back(brick_spheres[at]);
                      o.bins.push_back(brick_bins[at]);
                    }
        }
      task.set(done.fetch_add(made) + made);
    }
    FRAMELESS_CHECK(o.spheres.size() == points_in(run));
  };
  if (threads <= 0) threads = int(std::thread::hardware_concurrency());
  threads = std::clamp(threads, 1, runs);
  std::atomic<int> next{0};
  std::vector<std::jthread> workers;
  for (int t = 0; t < threads; ++t)
    workers.emplace_back([&] {
      for (int run; (run = next.fetch_add(1)) < runs;) make_run(run);
    });
  workers.clear();  // joins them
  return out;
}

}  // namespace frameless
