#include "scene/sphere_order.h"

#include <algorithm>
#include <cstdint>
#include <glm/common.hpp>
#include <glm/vec3.hpp>
#include <utility>

#include "util/check.h"

#include "util/progress.h"

namespace frameless {
namespace {

constexpr int kBitsPerAxis = 10;  // 2^30 cells: a few per sphere even at 100 million
constexpr int kRadixBits = 10;

// The bits of v spread to every third place (bit i to bit 3i).
uint32_t spread_by_three(uint32_t v) {
  v &= 0x3ff;
  v = (v | (v << 16)) & 0x30000ff;
  v = (v | (v << 8)) & 0x300f00f;
  v = (v | (v << 4)) & 0x30c30c3;
  v = (v | (v << 2)) & 0x9249249;
  return v;
}

}  // namespace

void sort_along_morton_curve(std::vector<glm::vec4>& spheres) {
  if (spheres.size() < 2) return;
  FRAMELESS_CHECK(spheres.size() < (uint64_t(1) << 32));
  progress::Task task("ordering spheres along a Morton curve", 4, "passes");
  glm::vec3 lower(HUGE_VALF), upper(-HUGE_VALF);
  for (const glm::vec4& s : spheres) {
    lower = glm::min(lower, glm::vec3(s));
    upper = glm::max(upper, glm::vec3(s));
  }
  const glm::vec3 extent = upper - lower;
  const float cells = float((1 << kBitsPerAxis) - 1);
  const glm::vec3 scale = glm::vec3(cells) / glm::max(extent, glm::vec3(1e-30f));
  // Each key: the centre's Morton code above, the sphere's index below (32 bits: a set holds
  // at most 100 million), so that equal codes keep their order and the sort is a permutation.
  std::vector<uint64_t> keys(spheres.size()), scratch(spheres.size());
  for (size_t i = 0; i < spheres.size(); ++i) {
    const glm::uvec3 cell = glm::uvec3(glm::clamp((glm::vec3(spheres[i]) - lower) * scale, 0.0f, cells));
    const uint64_t code = spread_by_three(cell.x) | spread_by_three(cell.y) << 1 | spread_by_three(cell.z) << 2;
    keys[i] = code << 32 | uint64_t(i);
  }
  task.set(1);
  // Least significant digit first over the code's 30 bits: three stable passes of 10 bits.
  for (int shift = 32; shift < 32 + 3 * kBitsPerAxis; shift += kRadixBits) {
    std::vector<size_t> start(size_t(1) << kRadixBits, 0);
    for (uint64_t k : keys) ++start[(k >> shift) & ((1u << kRadixBits) - 1)];
    size_t at = 0;
    for (size_t& s : start) at += std::exchange(s, at);
    for (uint64_t k : keys) scratch[start[(k >> shift) & ((1u << kRadixBits) - 1)]++] = k;
    keys.swap(scratch);
    task.set(uint64_t(2 + (shift - 32) / kRadixBits));
  }
  scratch = {};
  std::vector<glm::vec4> sorted(spheres.size());
  for (size_t i = 0; i < keys.size(); ++i) sorted[i] = spheres[keys[i] & 0xffffffffu];
  spheres.swap(sorted);
}

}  // namespace frameless
