#pragma once
// The paper's single-sample soft shadows (section 3.2; Parker et al. 1998): one shadow ray
// toward the centre of a spherical light, and every occluder it passes within delta(t) = R t / D
// of counts, where t is the occluder's distance along the ray, R the light's radius and D the
// light's distance. Inside the occluder shrunk by delta the light is hidden; outside the occluder
// grown by delta it is fully visible; between, the visible fraction is the part of the light's
// disc not covered by the occluder's edge. The occluders sit in a BVH of their own whose boxes
// are grown by the largest delta any ray can need (R, since t <= D), so none is missed.
//
// Triangle meshes: only the mesh's silhouette edges (as seen along the shadow ray) make a
// penumbra; an edge two triangles share that faces the same way is inside the mesh's shadow, so
// no light leaks along it.

#include <embree3/rtcore.h>

#include <array>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <memory>
#include <vector>

#include "embree/handles.h"
#include "scene/scene_state.h"

namespace frameless {

// Visible fraction of a unit disc whose centre lies at signed distance a (in disc radii) outside
// a straight occluding edge: 0 at a <= -1, 1/2 at a = 0, 1 at a >= 1.
float disc_visible_fraction(float a);

// The light is a disc of radius delta around the ray where it passes the occluder; the
// occluder's silhouette is at signed distance `outside` from the ray (> 0: the ray misses it).
inline float penumbra_visibility(float outside, float delta) {
  if (!(delta > 0.0f)) return outside > 0.0f ? 1.0f : 0.0f;
  return disc_visible_fraction(outside / delta);
}

// The penumbra term of one sphere (centre c, radius r) for the shadow ray p + t l, t in (t_min, D).
float sphere_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, glm::vec3 c, float r);

class PenumbraScene {
 public:
  // max_light_radius: the largest R of any light, by which every box grows.
  PenumbraScene(RTCDevice device, float max_light_radius, float ray_epsilon);
  ~PenumbraScene();
  PenumbraScene(const PenumbraScene&) = delete;
  PenumbraScene& operator=(const PenumbraScene&) = delete;

  // Each keeps the geometry it is given (its callbacks read it), so callers move it in.
  void add_spheres(std::vector<glm::vec4> spheres);
  void add_triangles(std::vector<glm::vec3> vertices, std::vector<glm::uvec3> triangles);
  // A geometry (spline surfaces) that keeps hard shadows: its own occlusion callback decides.
  void add_hard_occluder(RTCGeometry geometry);
  void commit();

  // Visible fraction in [0, 1] of a spherical light of radius R at distance D along unit l from p.
  float visibility(glm::vec3 p, glm::vec3 l, float D, float R, const SceneState& state = {}) const;

 private:
  struct Spheres;
  struct Triangles;
  // A user geometry over `count` primitives of `user`, answering occlusion queries only.
  void attach(void* user, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded);

  RTCDevice device_;
  float grow_;
  float epsilon_;
  embree::Scene scene_;
  std::vector<std::unique_ptr<Spheres>> spheres_;
  std::vector<std::unique_ptr<Triangles>> triangles_;
};

// One triangle's penumbra term given its vertices and, per edge (v0v1, v1v2, v2v0), whether that
// edge is on the mesh's silhouette for direction l. Exposed for the tests.
float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette);

}  // namespace frameless
