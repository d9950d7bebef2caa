#pragma once
// The paper's single-sample soft shadows (section 3.2; Parker et al. 1998): one shadow ray
// toward the centre of a spherical light, and every occluder it passes within delta(t) = R t / D
// of counts, where t is the occluder's distance along the ray, R the light's radius and D the
// light's distance. Inside the occluder shrunk by delta the light is hidden; outside the occluder
// grown by delta it is fully visible; between, the visible fraction is the part of the light's
// disc not covered by the occluder's edge. The occluders sit in BVHs of their own whose boxes
// are grown by the largest delta a ray can need there: the shadow ray is cut into segments
// ending at fractions f of D a factor 2 apart (..., D/4, D/2, D), and the segment ending at f D
// is tested against a BVH whose boxes grow by f R, the most delta(t) can be in it. (A factor
// sqrt(2) met fewer candidates but cost twice the traversals: slower on meshes, no faster on
// spheres.)
// Near the receiver, where occluders crowd, boxes are then barely grown (a single BVH grown by R,
// the least that misses none for t up to D, made each ray meet every triangle within R of it).
// The smallest f is where f R reaches the occluders' median size (growing boxes less than the
// primitives themselves gains nothing, and each level costs a traversal), at least 1/1024: a
// floor of two big triangles gets one level, the 96k-triangle knot seven.
//
// Triangle meshes (mesh_silhouette.h): whether a mesh blocks the light's centre is one hard
// shadow ray against its triangles; the part of the light's disc it covers is that plus the terms
// of its silhouette edges (as each light's centre sees them) whose projection crosses the disc,
// found in the levels like every other occluder, each level adding the edges' parts in its own
// segment of the ray.

#include <embree3/rtcore.h>

#include <array>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <memory>
#include <vector>

#include "embree/handles.h"
#include "scene/mesh_silhouette.h"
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
  // The scene's lights (a light of radius 0 casts hard shadows and is never asked about here);
  // each light's levels grow by its own radius.
  struct Light {
    glm::vec3 centre;
    float radius;
  };
  PenumbraScene(RTCDevice device, std::vector<Light> lights, float ray_epsilon);
  ~PenumbraScene();
  PenumbraScene(const PenumbraScene&) = delete;
  PenumbraScene& operator=(const PenumbraScene&) = delete;

  // Each keeps the geometry it is given (its callbacks read it), so callers move it in.
  void add_spheres(std::vector<glm::vec4> spheres);
  void add_triangles(std::vector<glm::vec3> vertices, std::vector<glm::uvec3> triangles);
  // A geometry (spline surfaces) that keeps hard shadows: its own occlusion callback decides.
  void add_hard_occluder(RTCGeometry geometry);
  void commit();

  // Visible fraction in [0, 1] of light `light` seen from p: its centre at distance D along unit l.
  // `candidates`, when given, gets how many occluders (spheres, silhouette edges) the levels
  // handed to the query: its cost.
  float visibility(glm::vec3 p, glm::vec3 l, float D, size_t light, const SceneState& state = {},
                   unsigned* candidates = nullptr) const;

  // What a level's geometry points to (its group and the level's growth), for the callbacks.
  struct LevelUser {
    const void* group;
    float grow;
  };

 private:
  struct Spheres;
  struct Faces;
  struct Edges;
  struct Box {
    glm::vec3 lower, upper;
  };
  struct Level {
    float fraction;  // of D, where its segment ends
    embree::Scene scene;
  };
  // A light's occluders in a few boxes, ungrown; each level's are these grown by its growth (the
  // spline surfaces' are not grown). A segment that meets none skips its traversal: a shadow ray
  // far from every occluder costs a few slab tests, not a traversal per level.
  struct Reach {
    Box box;
    bool grows;
  };
  std::vector<std::vector<Reach>> reaches_;  // per light
  // A user geometry over `count` primitives of `group`, answering occlusion queries only; made in
  // the levels of every light (light < 0) or of one, by commit(), once the levels are known.
  struct Pending {
    const void* group;
    size_t count;
    RTCBoundsFunction bounds;
    RTCOccludedFunctionN occluded;
    int light;
  };
  void attach(const void* group, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded, int light,
              const std::vector<float>& sizes = {});
  std::vector<Pending> pending_;
  std::vector<RTCGeometry> hard_occluders_;
  std::vector<float> sizes_;  // a sample of the occluders' box diagonals

  RTCDevice device_;
  std::vector<Light> lights_;
  float epsilon_;
  std::vector<std::vector<Level>> levels_;  // per light; none for a light of radius 0
  std::vector<std::unique_ptr<LevelUser>> level_users_;
  std::vector<std::unique_ptr<Spheres>> spheres_;
  std::vector<std::unique_ptr<Faces>> faces_;  // per mesh
  std::vector<std::unique_ptr<Edges>> edges_;  // per mesh and light
  // The meshes' triangles, a scene per slot of a query's terms, for the layers a shadow ray
  // passes through.
  std::vector<embree::Scene> mesh_scenes_;
  // Each slot's triangles' bounds: a shadow ray that misses a slot's box skips its traversal
  // (the floor under the object its light shines on, every ray of every receiver).
  std::vector<Box> mesh_boxes_;
  size_t mesh_count_ = 0;
};

}  // namespace frameless
