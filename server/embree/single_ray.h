#pragma once
// One ray for rtcIntersect1 / rtcOccluded1: every field Embree reads, set once here rather than
// at each call (the defaults: no motion-blur time, every geometry's mask, no flags).

#include <embree3/rtcore.h>

#include <glm/vec3.hpp>

namespace frameless::embree {

inline RTCRay single_ray(glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
  RTCRay r;
  r.org_x = origin.x, r.org_y = origin.y, r.org_z = origin.z;
  r.dir_x = direction.x, r.dir_y = direction.y, r.dir_z = direction.z;
  r.tnear = t_near;
  r.tfar = t_far;
  r.time = 0.0f;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
  return r;
}

// The same with its hit record empty (no geometry, no instance), for rtcIntersect1.
inline RTCRayHit single_ray_hit(glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
  RTCRayHit rh;
  rh.ray = single_ray(origin, direction, t_near, t_far);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

}  // namespace frameless::embree
