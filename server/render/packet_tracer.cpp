#include "render/packet_tracer.h"

#include <embree3/rtcore.h>

#include <glm/geometric.hpp>

#include "embree/ray_fields.h"
#include "util/check.h"

namespace frameless {

void PacketTracer::trace(const Ray* rays, int count, Shading shading, PrimarySample* out, SampleContext& context,
                         SampleChannels* channels) const {
  FRAMELESS_CHECK(count > 0 && count <= kPacketSize);
  alignas(64) int valid[kPacketSize];
  RTCRayHit16 packet;
  for (int i = 0; i < kPacketSize; ++i) {
    const Ray& r = rays[i < count ? i : 0];
    valid[i] = i < count ? -1 : 0;
    embree::set_hit_lane(packet, i, r.origin, r.direction, 0.0f, HUGE_VALF);
  }
  TraceContext coherent(&context.state);
  coherent.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  rtcIntersect16(valid, scene_.rtc(), &coherent.rtc, &packet);
  context.counts.primary += uint64_t(count);
  for (int i = 0; i < count; ++i)
    if (packet.hit.geomID[i] != RTC_INVALID_GEOMETRY_ID) scene_.prefetch_hit(packet.hit.geomID[i], packet.hit.primID[i]);

  // Eyelight shades each hit as it is completed; full shading completes them all first, so the
  // shadow rays toward each light can be traced together.
  SurfaceHit surfaces[kPacketSize];
  bool hit[kPacketSize];
  for (int i = 0; i < count; ++i) {
    const Ray& ray = rays[i];
    SurfaceHit& surface = surfaces[i];
    float t_far = packet.ray.tfar[i];
    DynamicHit moving;
    hit[i] = true;
    if (!scene_.dynamic.empty() &&
        scene_.dynamic.intersect(ray.origin, ray.direction, 0.0f, t_far, context.state.time, moving)) {
      scene_.complete_dynamic_hit(ray, moving, surface);
    } else if (packet.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
      out[i] = tracer_.background_sample(ray, channels ? &channels[i] : nullptr);
      hit[i] = false;
      continue;
    } else {
      RTCHit h;
      h.Ng_x = packet.hit.Ng_x[i];
      h.Ng_y = packet.hit.Ng_y[i];
      h.Ng_z = packet.hit.Ng_z[i];
      h.u = packet.hit.u[i];
      h.v = packet.hit.v[i];
      h.primID = packet.hit.primID[i];
      h.geomID = packet.hit.geomID[i];
      scene_.complete_hit(ray, h, packet.ray.tfar[i], surface);
    }
    if (shading == Shading::eyelight)
      out[i] = WhittedTracer::hit_sample(ray, surface, glm::vec3(std::abs(glm::dot(surface.shading_normal, ray.direction))),
                                         channels ? &channels[i] : nullptr);
  }
  if (shading == Shading::eyelight) return;

  WhittedTracer::LightVisibility known[kPacketSize][WhittedTracer::kPacketLights];
  const bool found = tracer_.primary_visibility(rays, surfaces, hit, count, known, context);
  for (int i = 0; i < count; ++i) {
    if (!hit[i]) continue;
    const glm::vec3 radiance = tracer_.shade_primary_hit(rays[i], surfaces[i], context, found ? known[i] : nullptr);
    out[i] = WhittedTracer::hit_sample(rays[i], surfaces[i], radiance, channels ? &channels[i] : nullptr);
  }
}

}  // namespace frameless
