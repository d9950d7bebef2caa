#include "scene/mesh_generators.h"

#include <glm/geometric.hpp>

#include <cmath>

#include "util/check.h"

namespace frameless {
namespace {

glm::vec3 knot_point(const TorusKnotRecipe& k, float t) {
  float r = k.radius * (2.0f + std::cos(float(k.q) * t)) / 3.0f;
  return {r * std::cos(float(k.p) * t), r * std::sin(float(k.p) * t), -k.radius * std::sin(float(k.q) * t) / 3.0f};
}

}  // namespace

TriangleMesh make_torus_knot(const TorusKnotRecipe& k) {
  FRAMELESS_CHECK(k.segments >= 3 && k.sides >= 3);
  TriangleMesh mesh;
  const float two_pi = 6.2831853071795864f;
  for (int i = 0; i < k.segments; ++i) {
    float t = two_pi * float(i) / float(k.segments);
    float dt = two_pi / float(k.segments);
    glm::vec3 c = knot_point(k, t);
    glm::vec3 tangent = glm::normalize(knot_point(k, t + 0.5f * dt) - knot_point(k, t - 0.5f * dt));
    // A frame from the curvature direction (the knot never goes straight), made orthonormal.
    glm::vec3 towards = knot_point(k, t + dt) + knot_point(k, t - dt) - 2.0f * c;
    glm::vec3 normal = glm::normalize(towards - glm::dot(towards, tangent) * tangent);
    glm::vec3 binormal = glm::cross(tangent, normal);
    for (int j = 0; j < k.sides; ++j) {
      float a = two_pi * float(j) / float(k.sides);
      glm::vec3 n = std::cos(a) * normal + std::sin(a) * binormal;
      mesh.vertices.push_back(c + k.tube_radius * n);
      mesh.normals.push_back(n);
    }
  }
  auto at = [&](int i, int j) { return uint32_t((i % k.segments) * k.sides + (j % k.sides)); };
  for (int i = 0; i < k.segments; ++i)
    for (int j = 0; j < k.sides; ++j) {
      // (tangent, around) is right-handed with the outward normal, so this winding faces out.
      mesh.triangles.emplace_back(at(i, j), at(i + 1, j), at(i + 1, j + 1));
      mesh.triangles.emplace_back(at(i, j), at(i + 1, j + 1), at(i, j + 1));
    }
  return mesh;
}

}  // namespace frameless
