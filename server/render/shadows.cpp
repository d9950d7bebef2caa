#include "render/shadows.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <numbers>

#include "embree/packet_width.h"
#include "embree/ray_packet.h"
#include "scene/emitter_light.h"
#include "util/check.h"
#include "util/orthonormal_basis.h"

namespace frameless {

ShadowTester::CentreRay ShadowTester::centre_ray(glm::vec3 point, glm::vec3 normal, const Light& light) const {
  CentreRay r;
  r.origin = point + normal * scene_.ray_epsilon();
  const glm::vec3 offset = light.position - r.origin;
  r.distance = glm::length(offset);
  r.to_light = normal;
  r.decided = -1.0f;
  if (!(r.distance > 0.0f)) {
    r.decided = 1.0f;
    return r;
  }
  r.to_light = offset / r.distance;
  if (glm::dot(r.to_light, normal) <= 0.0f)
    r.decided = 0.0f;
  else if (!enabled_)
    r.decided = 1.0f;
  return r;
}

float ShadowTester::visibility(glm::vec3 point, glm::vec3 normal, size_t light_index, glm::vec3& to_light,
                               SampleContext& context) const {
  const Light& light = scene_.lights[light_index];
  const CentreRay r = centre_ray(point, normal, light);
  to_light = r.to_light;
  if (r.decided >= 0.0f) return r.decided;
  if (light.radius > 0.0f && r.distance > light.radius) {
    switch (scene_.shadows.method) {
      case ShadowMethod::hard: break;
      case ShadowMethod::beam: return beam(r.origin, light, scene_.beam(light_index), to_light, context);
      case ShadowMethod::approximate:
        // The paper's approximation is of a spherical light; an emitter's surface is sampled.
        if (light.emitter) return beam(r.origin, light, scene_.beam(light_index), to_light, context);
        return approximate(r.origin, light_index, to_light, r.distance, context);
      case ShadowMethod::stochastic:
        if (light.emitter) return stochastic_on_emitter(r.origin, *light.emitter, context);
        return stochastic(r.origin, light, to_light, r.distance, context);
    }
  }
  ++context.counts.shadow;
  return scene_.occluded(r.origin, to_light, 0.0f, r.distance * (1.0f - 1e-5f), context.state) ? 0.0f : 1.0f;
}

bool ShadowTester::hard_rays_only(size_t light) const {
  return !(scene_.lights[light].radius > 0.0f) || scene_.shadows.method == ShadowMethod::hard;
}

void ShadowTester::hard_visibility(const glm::vec3* points, const glm::vec3* normals, const bool* active, int count,
                                   size_t light_index, float* s, glm::vec3* to_light, SampleContext& context) const {
  FRAMELESS_CHECK(count <= 16 && hard_rays_only(light_index));
  const int width = embree::packet_width();
  for (int first = 0; first < count; first += width)
    embree::with_packet_width(width, [&]<int N>() {
      hard_packet<N>(points + first, normals + first, active + first, std::min(N, count - first), light_index, s + first,
                     to_light + first, context);
    });
}

template <int N>
void ShadowTester::hard_packet(const glm::vec3* points, const glm::vec3* normals, const bool* active, int count,
                               size_t light_index, float* s, glm::vec3* to_light, SampleContext& context) const {
  const Light& light = scene_.lights[light_index];
  embree::ShadowPacket<N> packet;
  CentreRay rays[N];
  for (int i = 0; i < count; ++i) {
    if (!active[i]) continue;
    const CentreRay& r = rays[i] = centre_ray(points[i], normals[i], light);
    to_light[i] = r.to_light;
    if (r.decided >= 0.0f) {
      s[i] = r.decided;
      continue;
    }
    packet.set(i, r.origin, r.to_light, 0.0f, r.distance * (1.0f - 1e-5f));
  }
  if (!packet.any_active()) return;
  TraceContext trace_context(&context.state);
  trace_context.rtc.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  packet.occluded(scene_.rtc(), &trace_context.rtc);
  for (int i = 0; i < count; ++i) {
    if (!packet.active(i)) continue;
    ++context.counts.shadow;
    // As Scene::occluded: the BVH's answer, or a moving object's.
    const bool blocked = packet.blocked(i) ||
                         (!scene_.dynamic.empty() && scene_.dynamic.occluded(rays[i].origin, rays[i].to_light, 0.0f,
                                                                             rays[i].distance * (1.0f - 1e-5f),
                                                                             context.state.time));
    s[i] = blocked ? 0.0f : 1.0f;
  }
}

float ShadowTester::beam(glm::vec3 origin, const Light& light, const LightBeam& beam, glm::vec3 to_light,
                         SampleContext& context) const {
  return embree::with_packet_width(embree::packet_width(),
                                   [&]<int N>() { return beam_packets<N>(origin, light, beam, to_light, context); });
}

template <int N>
float ShadowTester::beam_packets(glm::vec3 origin, const Light& light, const LightBeam& beam, glm::vec3 to_light,
                                 SampleContext& context) const {
  Basis disc{};
  if (!beam.fixed) disc = orthonormal_basis(to_light);
  const int n = int(beam.disc.size());
  int visible = 0;
  for (int first = 0; first < n; first += N) {
    const int count = std::min(N, n - first);
    embree::ShadowPacket<N> packet;
    glm::vec3 direction[N];
    float length[N];
    for (int i = 0; i < count; ++i) {
      glm::vec2 d = beam.disc[size_t(first + i)];
      glm::vec3 target = beam.fixed ? beam.points[size_t(first + i)]
                                    : light.position + light.radius * (d.x * disc.u + d.y * disc.w);
      glm::vec3 offset = target - origin;
      length[i] = glm::length(offset);
      direction[i] = offset / length[i];
      packet.set(i, origin, direction[i], 0.0f, length[i] * (1.0f - 1e-5f));
    }
    TraceContext trace_context(&context.state);
    packet.occluded(scene_.rtc(), &trace_context.rtc);
    for (int i = 0; i < count; ++i) {
      if (packet.blocked(i)) continue;
      if (!scene_.dynamic.empty() &&
          scene_.dynamic.occluded(origin, direction[i], 0.0f, length[i] * (1.0f - 1e-5f), context.state.time))
        continue;
      ++visible;
    }
  }
  context.counts.shadow += uint64_t(n);
  return float(visible) / float(n);
}

float ShadowTester::stochastic(glm::vec3 origin, const Light& light, glm::vec3 to_light, float distance,
                               SampleContext& context) const {
  // A point uniform in area on the light's disc as seen from here.
  const auto [u, w] = orthonormal_basis(to_light);
  float r = light.radius * std::sqrt(context.random.uniform());
  float a = 2.0f * std::numbers::pi_v<float> * context.random.uniform();
  glm::vec3 offset = to_light * distance + r * (std::cos(a) * u + std::sin(a) * w);
  float length = glm::length(offset);
  ++context.counts.shadow;
  return scene_.occluded(origin, offset / length, 0.0f, length * (1.0f - 1e-5f), context.state) ? 0.0f : 1.0f;
}

float ShadowTester::stochastic_on_emitter(glm::vec3 origin, const EmitterSurface& emitter,
                                          SampleContext& context) const {
  // A point uniform in area on the emitter; the ray ends just short of it.
  const glm::vec3 target = emitter.point_at(context.random.uniform(), context.random.uniform(), context.random.uniform());
  const glm::vec3 offset = target - origin;
  const float length = glm::length(offset);
  if (!(length > 0.0f)) return 1.0f;
  ++context.counts.shadow;
  return scene_.occluded(origin, offset / length, 0.0f, length * (1.0f - 1e-5f), context.state) ? 0.0f : 1.0f;
}

float ShadowTester::approximate(glm::vec3 origin, size_t light_index, glm::vec3 to_light, float distance,
                                SampleContext& context) const {
  const Light& light = scene_.lights[light_index];
  ++context.counts.shadow;
  float s = scene_.penumbra()->visibility(origin, to_light, distance, light_index, context.state);
  for (const BouncingSphere& ball : scene_.dynamic.spheres()) {
    if (s <= 0.0f) break;
    s = std::min(s, sphere_penumbra(origin, to_light, scene_.ray_epsilon(), distance, light.radius, ball.center_at(context.state.time),
                                    ball.radius));
  }
  return s;
}

}  // namespace frameless
