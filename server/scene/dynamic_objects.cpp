#include "scene/dynamic_objects.h"

#include <cmath>
#include <glm/geometric.hpp>

namespace frameless {

BouncingSphere BouncingSphere::starting_at(glm::vec3 center, float radius, glm::vec3 up, float floor, float gravity,
                                           float upward_speed) {
  BouncingSphere b;
  b.up = glm::normalize(up);
  b.radius = radius;
  b.gravity = gravity;
  float height = std::max(0.0f, glm::dot(center, b.up) - radius - floor);  // gap under the ball now
  b.rest = center + (floor + radius - glm::dot(center, b.up)) * b.up;
  b.peak = height + upward_speed * upward_speed / (2.0f * gravity);
  // Between contacts the gap is peak - g/2 (tau - T/2)^2 and the upward speed g (T/2 - tau).
  b.phase = b.period() / 2.0f - upward_speed / gravity;
  return b;
}

float BouncingSphere::period() const { return 2.0f * std::sqrt(2.0f * peak / gravity); }

glm::vec3 BouncingSphere::center_at(float time) const {
  float T = period();
  if (!(T > 0.0f)) return rest;
  float tau = std::fmod(time + phase, T);
  if (tau < 0.0f) tau += T;
  float from_top = tau - T / 2.0f;
  float gap = std::max(0.0f, peak - 0.5f * gravity * from_top * from_top);
  return rest + gap * up;
}

bool intersect_sphere(glm::vec3 o, glm::vec3 d, glm::vec3 c, float r, float t_min, float t_max, float& t) {
  glm::vec3 oc = o - c;
  float b = glm::dot(oc, d);
  // The discriminant from the closest approach keeps precision for small spheres far away.
  glm::vec3 closest = oc - b * d;
  float disc = r * r - glm::dot(closest, closest);
  if (disc < 0.0f) return false;
  float root = std::sqrt(disc);
  float near = -b - root, far = -b + root;
  if (near > t_min && near < t_max) return t = near, true;
  if (far > t_min && far < t_max) return t = far, true;
  return false;
}

bool DynamicObjects::intersect(glm::vec3 origin, glm::vec3 direction, float t_min, float& t_max, float time,
                               DynamicHit& hit) const {
  bool found = false;
  for (const BouncingSphere& s : spheres_) {
    glm::vec3 c = s.center_at(time);
    float t;
    if (!intersect_sphere(origin, direction, c, s.radius, t_min, t_max, t)) continue;
    t_max = t;
    hit = {t, glm::normalize(origin + t * direction - c), s.material, s.object};
    found = true;
  }
  return found;
}

bool DynamicObjects::occluded(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, float time) const {
  for (const BouncingSphere& s : spheres_) {
    float t;
    if (intersect_sphere(origin, direction, s.center_at(time), s.radius, t_min, t_max, t)) return true;
  }
  return false;
}

}  // namespace frameless
