#pragma once
// How much of a light a surface point sees: the shadow term s of Equation 1, by the scene's
// shadow method (section 3.2): hard (one ray to the centre), beam (a fixed set of points on the
// light's disc, traced a packet at a time), the paper's approximation (one ray,
// occluders with inner and outer offsets: scene/penumbra_scene.h) or stochastic (one random
// point per sample, for frameless blending to converge). Point lights are always hard.

#include <glm/vec3.hpp>

#include "render/sample_context.h"
#include "scene/scene.h"

namespace frameless {

class ShadowTester {
 public:
  // enabled: false makes every light visible (s = 1), trading shadows for speed.
  ShadowTester(const Scene& scene, bool enabled) : scene_(scene), enabled_(enabled) {}

  // s in [0, 1] for `light` seen from `point` (on a surface with outward normal `normal`, facing
  // the viewer), and the unit direction toward the light's centre. 0 when the light is behind.
  float visibility(glm::vec3 point, glm::vec3 normal, size_t light, glm::vec3& to_light, SampleContext& context) const;

  // Whether visibility() answers `light` with at most one hard ray at every point (a point
  // light, or hard shadows), so that hard_visibility can answer many points at once.
  bool hard_rays_only(size_t light) const;
  // visibility() at points[i] with normals[i], for the i < count (count <= 16) where active[i],
  // for a light that hard_rays_only: the rays go through rtcOccludedN together, N the process's
  // packet width (rays from
  // neighbouring pixels toward one point run through the same nodes). The same answers as
  // visibility(), point by point.
  void hard_visibility(const glm::vec3* points, const glm::vec3* normals, const bool* active, int count,
                       size_t light, float* s, glm::vec3* to_light, SampleContext& context) const;

 private:
  // The segment from just off the surface toward the light's centre, or the answer that needs
  // no ray (decided >= 0: the light is behind the surface or at the point, or shadows are off).
  struct CentreRay {
    glm::vec3 origin, to_light;
    float distance;
    float decided;
  };
  CentreRay centre_ray(glm::vec3 point, glm::vec3 normal, const Light& light) const;
  template <int N>
  void hard_packet(const glm::vec3* points, const glm::vec3* normals, const bool* active, int count, size_t light,
                   float* s, glm::vec3* to_light, SampleContext& context) const;
  float beam(glm::vec3 origin, const Light& light, const LightBeam& beam, glm::vec3 to_light,
             SampleContext& context) const;
  template <int N>
  float beam_packets(glm::vec3 origin, const Light& light, const LightBeam& beam, glm::vec3 to_light,
                     SampleContext& context) const;
  float stochastic(glm::vec3 origin, const Light& light, glm::vec3 to_light, float distance,
                   SampleContext& context) const;
  float stochastic_on_emitter(glm::vec3 origin, const EmitterSurface& emitter, SampleContext& context) const;
  float approximate(glm::vec3 origin, size_t light_index, glm::vec3 to_light, float distance,
                    SampleContext& context) const;

  const Scene& scene_;
  bool enabled_;
};

}  // namespace frameless
