#pragma once
// The fields of a ray that Embree reads, set in one place for one ray (rtcIntersect1 /
// rtcOccluded1) and for one lane of a packet (rtcIntersect4/8/16, rtcOccluded4/8/16): no
// motion-blur time, every geometry's mask, no flags; a hit record starts empty (no geometry, no
// instance).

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

// The same with its hit record empty, for rtcIntersect1.
inline RTCRayHit single_ray_hit(glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
  RTCRayHit rh;
  rh.ray = single_ray(origin, direction, t_near, t_far);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

// Lane i of a packet of rays (RTCRay4, RTCRay8, RTCRay16); its id is the lane.
template <typename RayPacket>
inline void set_lane(RayPacket& packet, int i, glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
  packet.org_x[i] = origin.x, packet.org_y[i] = origin.y, packet.org_z[i] = origin.z;
  packet.dir_x[i] = direction.x, packet.dir_y[i] = direction.y, packet.dir_z[i] = direction.z;
  packet.tnear[i] = t_near;
  packet.tfar[i] = t_far;
  packet.time[i] = 0.0f;
  packet.mask[i] = ~0u;
  packet.id[i] = unsigned(i);
  packet.flags[i] = 0;
}

// Lane i of a packet of rays with hits (RTCRayHit4, RTCRayHit8, RTCRayHit16), its hit empty.
template <typename RayHitPacket>
inline void set_hit_lane(RayHitPacket& packet, int i, glm::vec3 origin, glm::vec3 direction, float t_near,
                         float t_far) {
  set_lane(packet.ray, i, origin, direction, t_near, t_far);
  packet.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
  packet.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
}

}  // namespace frameless::embree
