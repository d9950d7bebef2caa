#pragma once
// The paper's Whitted-style ray tracer: Equation 1 for every light, with the material classes of
// section 3.1 computing only their non-zero terms, shadows by the scene's method
// (render/shadows.h), mirror reflection and refraction up to the scene's max_depth.
// Stateless and const: any number of render threads may share one.

#include <cstdint>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "render/sample_context.h"
#include "render/shadows.h"
#include "scene/scene.h"

namespace frameless {

// What a primary ray found, for per-pixel state (object id, depth) as well as colour.
struct PrimarySample {
  glm::vec3 color{0.0f};  // clamped to [0, 1]: what a display shows
  float depth = HUGE_VALF;
  uint32_t object = UINT32_MAX;  // UINT32_MAX: background
};

// What float outputs keep of a primary sample besides: kept apart from PrimarySample, which the
// interactive engines fill by the million and which costs them 8% in eyelight when it is twice
// the size.
struct SampleChannels {
  glm::vec3 radiance{0.0f};  // linear and unclamped
  glm::vec3 normal{0.0f};    // the shading normal, unit, facing the ray; 0: background
};

class WhittedTracer {
 public:
  // shadows: false makes every light visible (s = 1), trading shadows for speed.
  explicit WhittedTracer(const Scene& scene, bool shadows = true) : scene_(scene), shadows_(scene, shadows) {}

  PrimarySample trace_primary(const Ray& ray, SampleContext& context) const;

  // A light's shadow term s and direction at a hit, found before shading it.
  struct LightVisibility {
    float s;
    glm::vec3 to_light;
  };
  // Up to this many lights, a packet's primary hits trace their shadow rays together.
  static constexpr size_t kPacketLights = 4;
  // The shadow terms that shade_primary_hit will ask for at hits[i] (i < count <= 16, where
  // active[i]), each light's rays for all the hits traced at once (ShadowTester::hard_visibility).
  // False, filling nothing, where the lights are more than kPacketLights or one would trace its
  // shadows otherwise than by one hard ray: then shade_primary_hit traces its own.
  bool primary_visibility(const Ray* rays, const SurfaceHit* hits, const bool* active, int count,
                          LightVisibility (*known)[kPacketLights], SampleContext& context) const;
  // Shades a primary hit found elsewhere (a packet tracer), counting only what it traces: its
  // linear radiance, unclamped. known: the hit's primary_visibility, when it was found.
  glm::vec3 shade_primary_hit(const Ray& ray, const SurfaceHit& hit, SampleContext& context,
                              const LightVisibility* known = nullptr) const;
  // A primary ray that hit nothing: its sample, and its channels when asked for.
  // Inline: most of a view can be background, and a returned sample written field by field and
  // read back whole stalled the packet loop on store forwarding.
  PrimarySample background_sample(const Ray& ray, SampleChannels* channels = nullptr) const {
    const glm::vec3 radiance = scene_.background_radiance(ray.direction);
    if (channels) *channels = {radiance, glm::vec3(0.0f)};
    return {glm::clamp(radiance, 0.0f, 1.0f), HUGE_VALF, UINT32_MAX};
  }
  // A primary ray that hit `hit` with this radiance: likewise.
  // (Inline: the packet loop calls it for every sample.)
  static PrimarySample hit_sample(const Ray& ray, const SurfaceHit& hit, glm::vec3 radiance,
                                  SampleChannels* channels = nullptr) {
    if (channels)
      *channels = {radiance,
                   glm::dot(hit.shading_normal, ray.direction) > 0.0f ? -hit.shading_normal : hit.shading_normal};
    return {glm::clamp(radiance, 0.0f, 1.0f), hit.t, hit.object};
  }

  // Radiance arriving along the ray; depth counts bounces so far; weight is the product of the
  // coefficients that scale this ray's contribution to the pixel, so negligible rays are cut.
  glm::vec3 trace(const Ray& ray, int depth, float weight, SampleContext& context) const;

  const Scene& scene() const { return scene_; }

 private:
  // known: the lights' shadow terms at this hit, when they were traced beforehand.
  glm::vec3 shade(const Ray& ray, const SurfaceHit& hit, int depth, float weight, SampleContext& context,
                  const LightVisibility* known = nullptr) const;
  // A material's colour: its own, or its texture's at the hit.
  glm::vec3 material_color(int texture, glm::vec3 color, const SurfaceHit& hit) const;

  const Scene& scene_;
  ShadowTester shadows_;
};

}  // namespace frameless
