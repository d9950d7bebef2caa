#pragma once
// What a ray sees of its View's own state of a shared, immutable Scene: the scene time that
// places moving objects and the isovalue of each volume. Sessions showing one scene differ in
// these, so they travel with the ray (TraceContext, Embree's intersect context extended) rather
// than in the Scene.

#include <embree3/rtcore.h>

#include <array>
#include <cmath>
#include <cstddef>

namespace frameless {

inline constexpr size_t kMaxVolumes = 8;  // volumes one scene may hold

struct SceneState {
  float time = 0.0f;  // scene seconds
  // Per volume, in the scene's order; NaN: the volume's own isovalue from the scene file.
  std::array<float, kMaxVolumes> isovalues;
  SceneState() { isovalues.fill(NAN); }
};

// Every rtcIntersect and rtcOccluded call passes one of these, so user geometries (volumes)
// read the ray's SceneState from Embree's context argument.
struct TraceContext {
  RTCIntersectContext rtc;  // first: Embree's pointer is this object's
  const SceneState* state = nullptr;

  explicit TraceContext(const SceneState* s = nullptr) : state(s) { rtcInitIntersectContext(&rtc); }
  static const TraceContext& of(const RTCIntersectContext* context) {
    return *reinterpret_cast<const TraceContext*>(context);
  }
};

}  // namespace frameless
