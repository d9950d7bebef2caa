#pragma once
// A light that is a surface: the triangles of a model's emitter (MTL Ke, glTF emissive). The
// soft-shadow methods sample points on the triangles themselves (beam: a fixed stratified set,
// stochastic: one uniform by area per sample), so a shadow ray ends on the emitter, just short
// of it, and the emitter never shadows its own light. Two-sided, and like the renderer's other
// lights without falloff.

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <vector>

#include "scene/triangle_mesh.h"

namespace frameless {

struct Light;

class EmitterSurface {
 public:
  // Adds a mesh's triangles (world space); degenerate ones carry no area and are never chosen.
  void add(const TriangleMesh& mesh);

  float area() const { return total_area_; }
  size_t triangle_count() const { return corners_.size() / 3; }
  // The point of uniform area density for three uniforms in [0, 1): the first picks the
  // triangle by area, the other two the point in it.
  glm::vec3 point_at(float pick, float u, float v) const;
  // A point on the surface near its area-weighted centre (the centre of the triangle whose
  // centre is nearest it): the light's position, on the surface even when the surface is closed.
  glm::vec3 centre_point() const;
  // `count` fixed points spread over the surface by area (a Halton sequence), for the beam method.
  std::vector<glm::vec3> spread_points(int count) const;

 private:
  std::vector<glm::vec3> corners_;     // three per triangle
  std::vector<float> cumulative_area_;  // per triangle, the areas up to and including it
  float total_area_ = 0.0f;
  glm::vec3 weighted_centre_sum_{0.0f};
};

// The light of an emitter: at its centre point, with the radius of a disc of its area (so the
// shadow methods treat it as soft), and its colour.
Light emitter_light(std::shared_ptr<const EmitterSurface> surface, glm::vec3 color);

}  // namespace frameless
