#pragma once
// THE PACKET RULE: every ray packet the project hands Embree is a HitPacket<N> or a
// ShadowPacket<N> (N = 4, 8 or 16), never a bare RTCRayHitN. set() turns a lane on; every lane
// not set is made, as the packet is traced, an inert ray that Embree accepts (origin 0,
// direction +z, tnear 1 > tfar 0, every field set) with its valid word 0. Why: Embree reads lanes its valid mask excludes on
// some ISAs (AVX2 traces a 16-wide packet as two 8-wide halves and checks every lane of them),
// and Debian's build keeps its assertions, so a lane left as stack garbage aborts the process on
// those ISAs only. The inert lane's tnear > tfar makes it a ray that hits nothing even where a
// kernel ignores the mask, and its tfar 0 is never mistaken for an occluded ray (tfar < 0).
//
// The project's own geometry kernels get packets from Embree and obey the other half of the rule
// (user_geometry.h): read and write only the lanes whose valid word is set.

#include <embree3/rtcore.h>

#include <glm/vec3.hpp>

#include "embree/ray_fields.h"

namespace frameless::embree {

template <int N>
struct PacketTypes;
template <>
struct PacketTypes<4> {
  using Ray = RTCRay4;
  using RayHit = RTCRayHit4;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect4(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded4(v, s, c, r); }
};
template <>
struct PacketTypes<8> {
  using Ray = RTCRay8;
  using RayHit = RTCRayHit8;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect8(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded8(v, s, c, r); }
};
template <>
struct PacketTypes<16> {
  using Ray = RTCRay16;
  using RayHit = RTCRayHit16;
  static void intersect(const int* v, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect16(v, s, c, r); }
  static void occluded(const int* v, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded16(v, s, c, r); }
};

// Lane i of a packet made inert: see the rule above.
template <typename RayLanes>
inline void set_inert_lane(RayLanes& packet, int i) {
  set_lane(packet, i, glm::vec3(0.0f), glm::vec3(0.0f, 0.0f, 1.0f), 1.0f, 0.0f);
}

// The block of pixels an N-ray packet of primary rays covers when it is to be coherent: 2 x 2,
// 4 x 2 or 4 x 4 (the engines' square chunks give the same).
template <int N>
struct PacketBlock {
  static constexpr int width = N == 4 ? 2 : 4;
  static constexpr int height = N / width;
};

// The valid words of an N-wide packet, Embree's mask: every lane starts off (and inert once
// traced), set() turns one on.
template <int N>
class PacketLanes {
 public:
  static constexpr int kWidth = N;

  bool active(int i) const { return valid_[i] != 0; }
  bool any_active() const {
    for (int i = 0; i < N; ++i)
      if (valid_[i]) return true;
    return false;
  }
  const int* valid() const { return valid_; }

 protected:
  PacketLanes() {
    for (int i = 0; i < N; ++i) valid_[i] = 0;
  }
  alignas(64) int valid_[N];
};

// N rays with hit records, for rtcIntersectN. Lanes never set() are made inert as the packet is
// traced, so the rays a caller sets are written once (the packet loop is per pixel, and 16 lanes
// of 20 fields each cost the engines measurably).
template <int N>
class HitPacket : public PacketLanes<N> {
  using PacketLanes<N>::valid_;

 public:
  void set(int i, glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
    set_hit_lane(packet_, i, origin, direction, t_near, t_far);
    valid_[i] = -1;
  }
  void intersect(RTCScene scene, RTCIntersectContext* context) {
    make_unset_lanes_inert();
    PacketTypes<N>::intersect(valid_, scene, context, &packet_);
  }

  bool hit(int i) const { return packet_.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID; }
  float t_far(int i) const { return packet_.ray.tfar[i]; }
  unsigned geom_id(int i) const { return packet_.hit.geomID[i]; }
  unsigned prim_id(int i) const { return packet_.hit.primID[i]; }
  // Lane i's hit as rtcIntersect1 would have returned it.
  RTCHit hit_record(int i) const {
    RTCHit h;
    h.Ng_x = packet_.hit.Ng_x[i];
    h.Ng_y = packet_.hit.Ng_y[i];
    h.Ng_z = packet_.hit.Ng_z[i];
    h.u = packet_.hit.u[i];
    h.v = packet_.hit.v[i];
    h.primID = packet_.hit.primID[i];
    h.geomID = packet_.hit.geomID[i];
    h.instID[0] = packet_.hit.instID[0][i];
    return h;
  }
  // For tests that poison or inspect lanes directly.
  typename PacketTypes<N>::RayHit& raw() { return packet_; }
  const typename PacketTypes<N>::RayHit& raw() const { return packet_; }
  void make_unset_lanes_inert() {
    for (int i = 0; i < N; ++i) {
      if (valid_[i]) continue;
      set_inert_lane(packet_.ray, i);
      packet_.hit.geomID[i] = packet_.hit.instID[0][i] = packet_.hit.primID[i] = RTC_INVALID_GEOMETRY_ID;
      packet_.hit.Ng_x[i] = packet_.hit.Ng_y[i] = packet_.hit.Ng_z[i] = 0.0f;
      packet_.hit.u[i] = packet_.hit.v[i] = 0.0f;
    }
  }

 private:
  typename PacketTypes<N>::RayHit packet_;
};

// N rays without hit records, for rtcOccludedN.
template <int N>
class ShadowPacket : public PacketLanes<N> {
  using PacketLanes<N>::valid_;

 public:
  void set(int i, glm::vec3 origin, glm::vec3 direction, float t_near, float t_far) {
    set_lane(packet_, i, origin, direction, t_near, t_far);
    valid_[i] = -1;
  }
  void occluded(RTCScene scene, RTCIntersectContext* context) {
    make_unset_lanes_inert();
    PacketTypes<N>::occluded(valid_, scene, context, &packet_);
  }
  // Embree marks an occluded ray with tfar = -inf.
  bool blocked(int i) const { return packet_.tfar[i] < 0.0f; }
  typename PacketTypes<N>::Ray& raw() { return packet_; }
  const typename PacketTypes<N>::Ray& raw() const { return packet_; }
  void make_unset_lanes_inert() {
    for (int i = 0; i < N; ++i)
      if (!valid_[i]) set_inert_lane(packet_, i);
  }

 private:
  typename PacketTypes<N>::Ray packet_;
};

// Calls f.template operator()<N>() for the packet width given (4, 8 or 16): one switch for every
// caller that picks the width at run time.
template <typename F>
decltype(auto) with_packet_width(int width, F&& f) {
  switch (width) {
    case 4: return f.template operator()<4>();
    case 8: return f.template operator()<8>();
    default: return f.template operator()<16>();
  }
}

}  // namespace frameless::embree
