#include "scene/emitter_light.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>

#include "scene/scene.h"

namespace frameless {

void EmitterSurface::add(const TriangleMesh& mesh) {
  for (const glm::uvec3& t : mesh.triangles) {
    const glm::vec3 a = mesh.vertices[t.x], b = mesh.vertices[t.y], c = mesh.vertices[t.z];
    const float area = 0.5f * glm::length(glm::cross(b - a, c - a));
    if (!(area > 0.0f) || !std::isfinite(area)) continue;
    corners_.insert(corners_.end(), {a, b, c});
    total_area_ += area;
    cumulative_area_.push_back(total_area_);
    weighted_centre_sum_ += area * (a + b + c) / 3.0f;
  }
}

glm::vec3 EmitterSurface::point_at(float pick, float u, float v) const {
  if (cumulative_area_.empty()) return glm::vec3(0.0f);
  const float target = std::clamp(pick, 0.0f, 1.0f) * total_area_;
  const size_t i = std::min(size_t(std::lower_bound(cumulative_area_.begin(), cumulative_area_.end(), target) -
                                   cumulative_area_.begin()),
                            cumulative_area_.size() - 1);
  // Uniform in the triangle: fold the unit square's upper half back onto the lower.
  if (u + v > 1.0f) u = 1.0f - u, v = 1.0f - v;
  const glm::vec3 a = corners_[3 * i], b = corners_[3 * i + 1], c = corners_[3 * i + 2];
  return a + u * (b - a) + v * (c - a);
}

glm::vec3 EmitterSurface::centre_point() const {
  if (corners_.empty()) return glm::vec3(0.0f);
  const glm::vec3 centre = weighted_centre_sum_ / total_area_;
  glm::vec3 best = corners_[0];
  float best_distance = HUGE_VALF;
  for (size_t i = 0; i < corners_.size(); i += 3) {
    const glm::vec3 c = (corners_[i] + corners_[i + 1] + corners_[i + 2]) / 3.0f;
    const float d = glm::length(c - centre);
    if (d < best_distance) best_distance = d, best = c;
  }
  return best;
}

namespace {

float halton(uint32_t index, uint32_t base) {
  float f = 1.0f, r = 0.0f;
  for (; index > 0; index /= base) {
    f /= float(base);
    r += f * float(index % base);
  }
  return r;
}

}  // namespace

std::vector<glm::vec3> EmitterSurface::spread_points(int count) const {
  std::vector<glm::vec3> points;
  points.reserve(size_t(std::max(count, 0)));
  for (int i = 0; i < count; ++i) {
    // Stratified in the triangle choice, Halton in the point: every triangle of a two-triangle
    // quad gets its share, and the points do not clump.
    const float pick = (float(i) + 0.5f) / float(count);
    points.push_back(point_at(pick, halton(uint32_t(i) + 1, 2), halton(uint32_t(i) + 1, 3)));
  }
  return points;
}

Light emitter_light(std::shared_ptr<const EmitterSurface> surface, glm::vec3 color) {
  Light light;
  light.position = surface->centre_point();
  light.radius = std::sqrt(surface->area() / std::numbers::pi_v<float>);
  light.color = color;
  light.emitter = std::move(surface);
  return light;
}

}  // namespace frameless
