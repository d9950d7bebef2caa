#pragma once
// The ray loop every Embree user geometry's callbacks share (spline surfaces, isosurfaces):
// each valid ray of the packet unpacked, handed to the geometry's own test, and its hit or its
// occlusion written back in Embree's layout.

#include <embree3/rtcore.h>

#include <cmath>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace frameless::embree {

// What a user geometry's test found: where along the ray, the geometric normal (any length, the
// outward side) and the hit's (u, v).
struct UserHit {
  float t = 0.0f;
  glm::vec3 normal{0.0f};
  glm::vec2 uv{0.0f};
};

// `test(origin, direction, t_near, t_far, UserHit&) -> bool` per valid ray; a hit shortens the
// ray and fills Embree's hit record.
template <typename Test>
void intersect_each(const RTCIntersectFunctionNArguments* args, Test&& test) {
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, args->N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, args->N);
  const unsigned N = args->N;
  for (unsigned i = 0; i < N; ++i) {
    if (args->valid[i] == 0) continue;
    const glm::vec3 o(RTCRayN_org_x(ray, N, i), RTCRayN_org_y(ray, N, i), RTCRayN_org_z(ray, N, i));
    const glm::vec3 d(RTCRayN_dir_x(ray, N, i), RTCRayN_dir_y(ray, N, i), RTCRayN_dir_z(ray, N, i));
    UserHit h;
    if (!test(o, d, RTCRayN_tnear(ray, N, i), RTCRayN_tfar(ray, N, i), h)) continue;
    RTCRayN_tfar(ray, N, i) = h.t;
    RTCHitN_Ng_x(hit, N, i) = h.normal.x;
    RTCHitN_Ng_y(hit, N, i) = h.normal.y;
    RTCHitN_Ng_z(hit, N, i) = h.normal.z;
    RTCHitN_u(hit, N, i) = h.uv.x;
    RTCHitN_v(hit, N, i) = h.uv.y;
    RTCHitN_primID(hit, N, i) = args->primID;
    RTCHitN_geomID(hit, N, i) = args->geomID;
    RTCHitN_instID(hit, N, i, 0) = args->context->instID[0];
  }
}

// The same test for occlusion: a ray it hits is marked occluded (tfar = -inf).
template <typename Test>
void occluded_each(const RTCOccludedFunctionNArguments* args, Test&& test) {
  const unsigned N = args->N;
  for (unsigned i = 0; i < N; ++i) {
    if (args->valid[i] == 0) continue;
    const glm::vec3 o(RTCRayN_org_x(args->ray, N, i), RTCRayN_org_y(args->ray, N, i), RTCRayN_org_z(args->ray, N, i));
    const glm::vec3 d(RTCRayN_dir_x(args->ray, N, i), RTCRayN_dir_y(args->ray, N, i), RTCRayN_dir_z(args->ray, N, i));
    UserHit h;
    if (test(o, d, RTCRayN_tnear(args->ray, N, i), RTCRayN_tfar(args->ray, N, i), h))
      RTCRayN_tfar(args->ray, N, i) = -HUGE_VALF;
  }
}

}  // namespace frameless::embree
