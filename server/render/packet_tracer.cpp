#include "render/packet_tracer.h"

#include <embree3/rtcore.h>

#include <glm/geometric.hpp>

#include "embree/packet_width.h"
#include "embree/ray_packet.h"
#include "util/check.h"

namespace frameless {

PacketTracer::PacketTracer(const Scene& scene, const WhittedTracer& tracer)
    : scene_(scene), tracer_(tracer), width_(embree::packet_width()) {}

void PacketTracer::trace(const Ray* rays, int count, Shading shading, PrimarySample* out, SampleContext& context,
                         SampleChannels* channels) const {
  FRAMELESS_CHECK(count > 0 && count <= width_);
  embree::with_packet_width(width_, [&]<int N>() { trace_packet<N>(rays, count, shading, out, context, channels); });
}

template <int N>
void PacketTracer::trace_packet(const Ray* rays, int count, Shading shading, PrimarySample* out, SampleContext& context,
                                SampleChannels* channels) const {
  embree::HitPacket<N> packet;
  for (int i = 0; i < count; ++i) packet.set(i, rays[i].origin, rays[i].direction, 0.0f, HUGE_VALF);
  TraceContext coherent(&context.state);
  coherent.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  packet.intersect(scene_.rtc(), &coherent.rtc);
  context.counts.primary += uint64_t(count);
  for (int i = 0; i < count; ++i)
    if (packet.hit(i)) scene_.prefetch_hit(packet.geom_id(i), packet.prim_id(i));

  // The hit's surface, or the background's sample in out[i] (false).
  auto complete = [&](int i, SurfaceHit& surface) {
    const Ray& ray = rays[i];
    DynamicHit moving;
    float t_far = packet.t_far(i);
    if (!scene_.dynamic.empty() &&
        scene_.dynamic.intersect(ray.origin, ray.direction, 0.0f, t_far, context.state.time, moving)) {
      scene_.complete_dynamic_hit(ray, moving, surface);
      return true;
    }
    if (!packet.hit(i)) {
      out[i] = tracer_.background_sample(ray, channels ? &channels[i] : nullptr);
      return false;
    }
    scene_.complete_hit(ray, packet.hit_record(i), packet.t_far(i), surface);
    return true;
  };
  // Eyelight shades each hit as it is completed, with one SurfaceHit (an array of them is 48
  // bytes a ray to clear, which eyelight measured); full shading completes them all first, so
  // the shadow rays toward each light can be traced together.
  if (shading == Shading::eyelight) {
    for (int i = 0; i < count; ++i) {
      SurfaceHit surface;
      if (scene_.dynamic.empty() && packet.hit(i)) {
        // Only the normals: eyelight reads no point, uv or material.
        surface.t = packet.t_far(i);
        surface.object = scene_.complete_normals(packet.hit_record(i), surface.geometric_normal, surface.shading_normal);
      } else if (!complete(i, surface)) {
        continue;
      }
      out[i] = WhittedTracer::hit_sample(rays[i], surface,
                                         glm::vec3(std::abs(glm::dot(surface.shading_normal, rays[i].direction))),
                                         channels ? &channels[i] : nullptr);
    }
    return;
  }
  SurfaceHit surfaces[N];
  bool hit[N];
  for (int i = 0; i < count; ++i) hit[i] = complete(i, surfaces[i]);

  WhittedTracer::LightVisibility known[N][WhittedTracer::kPacketLights];
  const bool found = tracer_.primary_visibility(rays, surfaces, hit, count, known, context);
  for (int i = 0; i < count; ++i) {
    if (!hit[i]) continue;
    const glm::vec3 radiance = tracer_.shade_primary_hit(rays[i], surfaces[i], context, found ? known[i] : nullptr);
    out[i] = WhittedTracer::hit_sample(rays[i], surfaces[i], radiance, channels ? &channels[i] : nullptr);
  }
}

}  // namespace frameless
