#pragma once
// The paper's single-sample soft shadows (section 3.2; Parker et al. 1998): one shadow ray
// toward the centre of a spherical light, and every occluder it passes within delta(t) = R t / D
// of counts, where t is the occluder's distance along the ray, R the light's radius and D the
// light's distance. Inside the occluder shrunk by delta the light is hidden; outside the occluder
// grown by delta it is fully visible; between, the visible fraction is the part of the light's
// disc not covered by the occluder's edge. The occluders sit in BVHs of their own whose boxes
// are grown by the largest delta a ray can need there: the shadow ray is cut into segments
// ending at fractions f of D a factor sqrt(2) apart (..., D/2, D/sqrt(2), D), and the segment
// ending at f D is tested against a BVH whose boxes grow by f R, the most delta(t) can be in it.
// Near the receiver, where occluders crowd, boxes are then barely grown (a single BVH grown by R,
// the least that misses none for t up to D, made each ray meet every triangle within R of it).
// The smallest f is where f R reaches the occluders' median size (growing boxes less than the
// primitives themselves gains nothing, and each level costs a traversal), at least 1/1024: a
// floor of two big triangles gets one level, a finely tessellated knot about a dozen.
//
// Triangle meshes: a mesh is one occluder whose silhouette (as seen along the shadow ray) is made
// of its edges between a face turned toward the light and one turned away, or on its border. A
// ray the mesh blocks sees the light as far as the nearest silhouette edge within delta lets it
// (the inner penumbra), one it misses as far as the nearest such edge takes it away (the outer);
// an edge two triangles share that face the same way is inside the shadow, so no light leaks
// along it, and the inner penumbra is as wide as delta, however fine the mesh.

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

  // What a level's geometry points to (its group and the level's growth), for the callbacks.
  struct LevelUser {
    const void* group;
    float grow;
  };

 private:
  struct Spheres;
  struct Triangles;
  struct Level {
    float fraction;  // of D, where its segment ends
    embree::Scene scene;
  };
  // A user geometry over `count` primitives of `group`, answering occlusion queries only; made in
  // every level by commit(), once the levels are known.
  struct Pending {
    const void* group;
    size_t count;
    RTCBoundsFunction bounds;
    RTCOccludedFunctionN occluded;
  };
  void attach(const void* group, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded);
  std::vector<Pending> pending_;
  std::vector<RTCGeometry> hard_occluders_;
  std::vector<float> sizes_;  // a sample of the occluders' box diagonals

  RTCDevice device_;
  float grow_;
  float epsilon_;
  std::vector<Level> levels_;
  std::vector<std::unique_ptr<LevelUser>> level_users_;
  std::vector<std::unique_ptr<Spheres>> spheres_;
  std::vector<std::unique_ptr<Triangles>> triangles_;
};

// One triangle's penumbra term given its vertices and, per edge (v0v1, v1v2, v2v0), whether that
// edge is on the mesh's silhouette for direction l. Exposed for the tests.
float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette);

// One mesh's terms for one shadow ray, gathered over its triangles near the ray: whether any
// blocks the light's centre, and the nearest silhouette edge in units of delta at its depth.
struct SilhouetteTerms {
  bool blocked = false;
  float nearest = HUGE_VALF;
  float visibility() const;  // disc_visible_fraction(-nearest) when blocked, (+nearest) when not
};
// Adds one triangle (its silhouette edges per v0v1, v1v2, v2v0) to the terms; (bu, bw) an
// orthonormal basis across l.
void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& silhouette, SilhouetteTerms& terms);

}  // namespace frameless
