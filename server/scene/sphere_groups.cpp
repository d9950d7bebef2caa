#include "scene/sphere_groups.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include "embree/isa.h"
#include "util/check.h"

namespace frameless {
namespace {

constexpr uint32_t kNone = UINT32_MAX;
constexpr unsigned kGroup = SphereGroups::kGroupSize;

// Where a ray first meets a sphere within [tnear, tfar], or NaN (which no comparison holds for,
// so `t <= tfar` is the hit's test even where tfar is +inf): Embree's own sphere test (the
// perpendicular from the centre to the ray, then the half chord; front face first, else the
// back face from inside), so grouped and Embree's spheres agree. (ox, oy, oz) is the centre less
// the ray's origin, rd2 1 / |dir|^2. Branch-free, so that loops over it vectorise.
[[gnu::always_inline]] inline float sphere_hit(float ox, float oy, float oz, float r2, float dx, float dy, float dz,
                                               float rd2, float tnear, float tfar) {
  const float proj = (ox * dx + oy * dy + oz * dz) * rd2;
  const float px = ox - proj * dx, py = oy - proj * dy, pz = oz - proj * dz;
  const float chord2 = (r2 - (px * px + py * py + pz * pz)) * rd2;
  const float half_chord = std::sqrt(chord2 > 0.0f ? chord2 : 0.0f);
  const float front = proj - half_chord, back = proj + half_chord;
  const bool crosses = chord2 >= 0.0f;
  const bool hit_front = crosses & (tnear <= front) & (front <= tfar);
  const bool hit_back = crosses & (tnear <= back) & (back <= tfar);
  return hit_front ? front : hit_back ? back : std::numeric_limits<float>::quiet_NaN();
}

// The spheres [first, last) against the N rays of a packet, a sphere at a time across the lanes
// (Embree's RTCRayHitN stores each field's lanes contiguously, which is what vectorises). On a
// hit a lane's tfar shortens and best is the sphere (the later of equals); a lane not valid
// comes with tnear = +inf and never hits.
template <unsigned N>
[[gnu::always_inline]] inline void nearest_across_lanes(const float* org_x, const float* org_y, const float* org_z,
                                                        const float* dir_x, const float* dir_y, const float* dir_z,
                                                        const float* tnear, float* tfar, uint32_t* best,
                                                        const glm::vec4* s, uint32_t first, uint32_t last) {
  float rd2[N];
  for (unsigned i = 0; i < N; ++i) rd2[i] = 1.0f / (dir_x[i] * dir_x[i] + dir_y[i] * dir_y[i] + dir_z[i] * dir_z[i]);
  for (uint32_t j = first; j < last; ++j) {
    const glm::vec4 c = s[j];
    for (unsigned i = 0; i < N; ++i) {
      const float t = sphere_hit(c.x - org_x[i], c.y - org_y[i], c.z - org_z[i], c.w * c.w, dir_x[i], dir_y[i],
                                 dir_z[i], rd2[i], tnear[i], tfar[i]);
      const bool hit = t <= tfar[i];
      tfar[i] = hit ? t : tfar[i];
      best[i] = hit ? j : best[i];
    }
  }
}

// One ray against the spheres [first, last): a full group's spheres all at once (that loop
// vectorises), then the nearest; a partial group (a set's last) one by one. The same hits and
// the same choice among equals as nearest_across_lanes.
[[gnu::always_inline]] inline uint32_t nearest_for_one_ray(glm::vec3 o, glm::vec3 d, float tnear, float& tfar,
                                                           const glm::vec4* s, uint32_t first, uint32_t last) {
  const float rd2 = 1.0f / (d.x * d.x + d.y * d.y + d.z * d.z);
  uint32_t best = kNone;
  if (last - first == kGroup) {
    float t[kGroup];
    for (unsigned j = 0; j < kGroup; ++j) {
      const glm::vec4 c = s[first + j];
      t[j] = sphere_hit(c.x - o.x, c.y - o.y, c.z - o.z, c.w * c.w, d.x, d.y, d.z, rd2, tnear, tfar);
    }
    for (unsigned j = 0; j < kGroup; ++j)
      if (t[j] <= tfar) tfar = t[j], best = first + j;
    return best;
  }
  for (uint32_t j = first; j < last; ++j) {
    const glm::vec4 c = s[j];
    const float t = sphere_hit(c.x - o.x, c.y - o.y, c.z - o.z, c.w * c.w, d.x, d.y, d.z, rd2, tnear, tfar);
    if (t <= tfar) tfar = t, best = j;
  }
  return best;
}

// The nearest sphere of primitive primID's group for each valid lane of an N-ray packet; kNone
// where none is hit. tfar: the lanes' shortened distances.
template <unsigned N>
[[gnu::always_inline]] inline void nearest(const SphereGroups& self, unsigned primID, const int* valid, RTCRayN* ray,
                                           float* tfar, uint32_t* best) {
  const glm::vec4* s = self.spheres();
  const uint32_t first = primID * kGroup;
  const uint32_t last = uint32_t(std::min<size_t>(first + kGroup, self.count()));
  // The group's two or three cache lines at once: a crack's spheres are 560 MB, so they miss.
  __builtin_prefetch(s + first);
  __builtin_prefetch(s + std::min(first + 4, last - 1));
  __builtin_prefetch(s + last - 1);
  const float* ray_tnear = &RTCRayN_tnear(ray, N, 0);
  const float* ray_tfar = &RTCRayN_tfar(ray, N, 0);
  if constexpr (N == 1) {
    best[0] = kNone;
    if (!valid[0]) return;
    const glm::vec3 o(RTCRayN_org_x(ray, 1, 0), RTCRayN_org_y(ray, 1, 0), RTCRayN_org_z(ray, 1, 0));
    const glm::vec3 d(RTCRayN_dir_x(ray, 1, 0), RTCRayN_dir_y(ray, 1, 0), RTCRayN_dir_z(ray, 1, 0));
    tfar[0] = ray_tfar[0];
    best[0] = nearest_for_one_ray(o, d, ray_tnear[0], tfar[0], s, first, last);
  } else {
    // The packet rule's other half (embree/ray_packet.h): only valid lanes are read. The others
    // become a ray that cannot hit (tnear +inf) in local copies, so the loop across the lanes
    // still vectorises whatever Embree left in them (NaN, garbage).
    float org_x[N], org_y[N], org_z[N], dir_x[N], dir_y[N], dir_z[N], tnear[N];
    for (unsigned i = 0; i < N; ++i) {
      const bool on = valid[i] != 0;
      org_x[i] = on ? RTCRayN_org_x(ray, N, i) : 0.0f;
      org_y[i] = on ? RTCRayN_org_y(ray, N, i) : 0.0f;
      org_z[i] = on ? RTCRayN_org_z(ray, N, i) : 0.0f;
      dir_x[i] = on ? RTCRayN_dir_x(ray, N, i) : 0.0f;
      dir_y[i] = on ? RTCRayN_dir_y(ray, N, i) : 0.0f;
      dir_z[i] = on ? RTCRayN_dir_z(ray, N, i) : 1.0f;
      tnear[i] = on ? ray_tnear[i] : HUGE_VALF;
      tfar[i] = on ? ray_tfar[i] : 0.0f;
      best[i] = kNone;
    }
    nearest_across_lanes<N>(org_x, org_y, org_z, dir_x, dir_y, dir_z, tnear, tfar, best, s, first, last);
  }
}

template <unsigned N>
[[gnu::always_inline]] inline void intersect_packet(const RTCIntersectFunctionNArguments* args) {
  const auto& self = *static_cast<const SphereGroups*>(args->geometryUserPtr);
  RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, N);
  RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, N);
  float tfar[N];
  uint32_t best[N];
  nearest<N>(self, args->primID, args->valid, ray, tfar, best);
  for (unsigned i = 0; i < N; ++i) {
    if (best[i] == kNone) continue;
    const glm::vec4& c = self.spheres()[best[i]];
    RTCRayN_tfar(ray, N, i) = tfar[i];
    RTCHitN_Ng_x(hit, N, i) = RTCRayN_org_x(ray, N, i) + tfar[i] * RTCRayN_dir_x(ray, N, i) - c.x;
    RTCHitN_Ng_y(hit, N, i) = RTCRayN_org_y(ray, N, i) + tfar[i] * RTCRayN_dir_y(ray, N, i) - c.y;
    RTCHitN_Ng_z(hit, N, i) = RTCRayN_org_z(ray, N, i) + tfar[i] * RTCRayN_dir_z(ray, N, i) - c.z;
    RTCHitN_u(hit, N, i) = 0.0f;
    RTCHitN_v(hit, N, i) = 0.0f;
    RTCHitN_primID(hit, N, i) = best[i];
    RTCHitN_geomID(hit, N, i) = args->geomID;
    RTCHitN_instID(hit, N, i, 0) = args->context->instID[0];
  }
}

template <unsigned N>
[[gnu::always_inline]] inline void occluded_packet(const RTCOccludedFunctionNArguments* args) {
  const auto& self = *static_cast<const SphereGroups*>(args->geometryUserPtr);
  float tfar[N];
  uint32_t best[N];
  nearest<N>(self, args->primID, args->valid, args->ray, tfar, best);
  for (unsigned i = 0; i < N; ++i)
    if (best[i] != kNone) RTCRayN_tfar(args->ray, N, i) = -HUGE_VALF;
}

[[gnu::always_inline]] inline void group_intersect(const RTCIntersectFunctionNArguments* args) {
  switch (args->N) {
    case 1: intersect_packet<1>(args); break;
    case 4: intersect_packet<4>(args); break;
    case 8: intersect_packet<8>(args); break;
    case 16: intersect_packet<16>(args); break;
  }
}

[[gnu::always_inline]] inline void group_occluded(const RTCOccludedFunctionNArguments* args) {
  switch (args->N) {
    case 1: occluded_packet<1>(args); break;
    case 4: occluded_packet<4>(args); break;
    case 8: occluded_packet<8>(args); break;
    case 16: occluded_packet<16>(args); break;
  }
}

// The callbacks compiled twice, for AVX2 and for the baseline x86-64 (SSE2) the project builds
// for; make_geometry picks one. Chosen by hand, not by target_clones: its ifunc resolvers run
// before the thread sanitizer's runtime starts, which crashes the instrumented build. No FMA in
// either, so both give the same bits.
[[gnu::target("avx2")]] void group_intersect_avx2(const RTCIntersectFunctionNArguments* args) { group_intersect(args); }
[[gnu::target("avx2")]] void group_occluded_avx2(const RTCOccludedFunctionNArguments* args) { group_occluded(args); }
void group_intersect_baseline(const RTCIntersectFunctionNArguments* args) { group_intersect(args); }
void group_occluded_baseline(const RTCOccludedFunctionNArguments* args) { group_occluded(args); }

// The box around the spheres [first, min(first + kGroup, count)): one group's.
struct GroupBox {
  glm::vec3 lower{HUGE_VALF}, upper{-HUGE_VALF};
};
GroupBox group_box(const glm::vec4* spheres, size_t count, size_t first) {
  GroupBox box;
  for (size_t j = first; j < std::min(first + kGroup, count); ++j) {
    const glm::vec4& s = spheres[j];
    box.lower = glm::min(box.lower, glm::vec3(s) - s.w);
    box.upper = glm::max(box.upper, glm::vec3(s) + s.w);
  }
  return box;
}

void group_bounds(const RTCBoundsFunctionArguments* args) {
  const auto& self = *static_cast<const SphereGroups*>(args->geometryUserPtr);
  const GroupBox b = group_box(self.spheres(), self.count(), size_t(args->primID) * kGroup);
  *args->bounds_o = {b.lower.x, b.lower.y, b.lower.z, 0.0f, b.upper.x, b.upper.y, b.upper.z, 0.0f};
}

}  // namespace

SphereGroups::SphereGroups(const glm::vec4* spheres, size_t count, Kernels kernels)
    : spheres_(spheres), count_(count), kernels_(kernels) {
  // primID is a sphere's index, 32 bits (a scene file's sphere set holds at most 100 million).
  FRAMELESS_CHECK(count > 0 && count < (size_t(1) << 32) - kGroupSize);
}

float SphereGroups::fill_of_boxes(const glm::vec4* spheres, size_t count) {
  double spheres_volume = 0.0, boxes_volume = 0.0;
  for (size_t j = 0; j < count; ++j) spheres_volume += double(spheres[j].w) * double(spheres[j].w) * double(spheres[j].w);
  for (size_t first = 0; first < count; first += kGroupSize) {
    const GroupBox b = group_box(spheres, count, first);
    const glm::vec3 side = b.upper - b.lower;
    boxes_volume += double(side.x) * double(side.y) * double(side.z);
  }
  return boxes_volume > 0.0 ? float(4.0 / 3.0 * std::numbers::pi * spheres_volume / boxes_volume) : 0.0f;
}

SphereGroups::Callbacks SphereGroups::callbacks() const {
  // The process's Embree ISA decides (embree/isa.h), so a run capped at SSE4.2 runs no AVX2 anywhere.
  const bool avx2 = kernels_ == Kernels::avx2 || (kernels_ == Kernels::best && embree::isa_in_use() >= embree::Isa::avx2);
  if (avx2) return {group_intersect_avx2, group_occluded_avx2};
  return {group_intersect_baseline, group_occluded_baseline};
}

RTCGeometry SphereGroups::make_geometry(RTCDevice device) const {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(g, unsigned(group_count()));
  rtcSetGeometryUserData(g, const_cast<SphereGroups*>(this));
  rtcSetGeometryBoundsFunction(g, group_bounds, nullptr);
  const Callbacks c = callbacks();
  rtcSetGeometryIntersectFunction(g, c.intersect);
  rtcSetGeometryOccludedFunction(g, c.occluded);
  rtcCommitGeometry(g);
  return g;
}

}  // namespace frameless
