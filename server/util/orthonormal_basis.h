#pragma once
// Two unit vectors completing an orthonormal basis with a unit axis: for the disc of a light
// seen along a shadow ray, the two planes through a ray, the sides of a plane.

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace frameless {

struct Basis {
  glm::vec3 u, w;  // u x w = axis
};

inline Basis orthonormal_basis(glm::vec3 axis) {
  // Any vector not near the axis will do; x unless the axis is close to it.
  glm::vec3 helper = std::abs(axis.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 1, 0);
  glm::vec3 u = glm::normalize(glm::cross(helper, axis));
  return {u, glm::cross(axis, u)};
}

}  // namespace frameless
