#pragma once
// A loaded scene, ready to render: the camera it starts with, lights, ambient, materials and
// the Embree BVH over every object. Immutable once built (render threads share it without
// locks); built through SceneBuilder.

#include <embree3/rtcore.h>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "embree/handles.h"
#include "scene/camera.h"
#include "scene/dynamic_objects.h"
#include "scene/penumbra_scene.h"
#include "scene/scene_state.h"
#include "shading/ambient.h"
#include "shading/material.h"
#include "shading/texture.h"

namespace frameless {

class EmitterSurface;

struct Light {
  glm::vec3 position{0.0f};
  float radius = 0.0f;  // 0: a point light; > 0: a spherical light (soft shadows by the scene's method)
  glm::vec3 color{1.0f};
  // A surface that is the light (scene/emitter_light.h): the soft methods sample its triangles,
  // not a sphere; null for point and spherical lights.
  std::shared_ptr<const EmitterSurface> emitter;
};
// Every hit asks every light, and each soft light under the approximate method builds BVHs of its
// own over the occluders: a scene file's lights are bounded.
inline constexpr size_t kMaxLights = 64;

// How lights with a radius cast shadows (section 3.2). Point lights always cast hard shadows.
enum class ShadowMethod {
  hard,         // one ray to the light's centre
  beam,         // `beam_rays` rays to fixed points on the light's disc, traced as packets
  approximate,  // the paper's single-sample method: one ray, occluders with inner and outer offsets
  stochastic,   // one ray to a random point of the light per sample; blending converges it
};
const char* to_string(ShadowMethod method);

struct ShadowSettings {
  ShadowMethod method = ShadowMethod::hard;
  int beam_rays = 16;
};

// The beam method's rays for one light: points on the light's disc (unit disc, Vogel's spiral).
// When the light is far from everything, the disc faces the scene's centre from every point and
// its 3D points are precomputed once; otherwise the disc faces each shaded point.
struct LightBeam {
  std::vector<glm::vec2> disc;
  bool fixed = false;
  std::vector<glm::vec3> points;  // only when fixed
};

struct Background {
  bool ambient = false;  // true: the ambient's hemispheres seen in the ray's direction
  glm::vec3 color{0.0f};
};

struct RenderSettings {
  int width = 512;
  int height = 512;
  int samples_per_pixel = 1;
  int max_depth = 6;  // reflection and refraction bounces after the primary ray
};

struct Bounds {
  glm::vec3 lower{HUGE_VALF};
  glm::vec3 upper{-HUGE_VALF};
  void extend(glm::vec3 p);
  void extend(const Bounds& b);
  bool empty() const { return lower.x > upper.x; }
  glm::vec3 center() const { return 0.5f * (lower + upper); }
  float diagonal() const;
};

struct SurfaceHit {
  float t = 0.0f;
  glm::vec3 point{0.0f};
  glm::vec3 geometric_normal{0.0f};  // unit, the outward side as the geometry defines it
  glm::vec3 shading_normal{0.0f};    // unit, same side as geometric_normal
  glm::vec2 uv{0.0f};                // texture coordinates: mesh UVs, spline parameters
  uint32_t material = 0;
  uint32_t object = 0;
};

class SplineSurfaces;
class SphereGroups;
class Isosurface;
struct BezierPatch;

class Scene {
 public:
  ~Scene();
  Scene(Scene&&) noexcept;
  Scene& operator=(Scene&&) noexcept;

  std::string name;
  CameraSpec camera;
  std::vector<Light> lights;
  shading::Ambient ambient;
  Background background;
  std::vector<shading::Material> materials;
  std::vector<std::string> material_names;
  std::vector<shading::Texture> textures;  // indexed by materials' texture fields
  std::vector<std::string> texture_names;
  RenderSettings settings;
  ShadowSettings shadows;
  DynamicObjects dynamic;  // moving objects, outside the BVH
  // What the loader did not take as authored, or chose in the file's place (a model's default
  // light): one line each, said on stderr and in the hello.
  std::vector<std::string> notes;
  // The cameras a model file holds, by name (the hello lists them; a client picks one by sending
  // it as its camera). The scene's camera is the first, unless the scene file chose another.
  struct Viewpoint {
    std::string name;
    CameraSpec camera;
  };
  std::vector<Viewpoint> viewpoints;

  const Bounds& bounds() const { return bounds_; }
  size_t object_count() const { return object_count_; }
  size_t primitive_count() const { return primitive_count_; }
  RTCScene rtc() const { return rtc_scene_.get(); }

  // The nearest hit along the ray with t in (t_min, t_max), or false; dynamic objects are where
  // they are at the state's time, volumes show the state's isovalues.
  bool intersect(const Ray& ray, float t_min, float t_max, SurfaceHit& hit, const SceneState& state = {}) const;
  // Whether anything blocks the segment origin + t dir, t in (t_min, t_max).
  bool occluded(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, const SceneState& state = {}) const;
  // Completes a hit from Embree's record (normals, point, material), for packet tracers.
  void complete_hit(const Ray& ray, const RTCHit& rtc_hit, float t, SurfaceHit& hit) const;
  // Of that, only what eyelight shades with: the unit geometric normal and the shading normal
  // on its side (the same bits as complete_hit's); returns the hit's object.
  uint32_t complete_normals(const RTCHit& rtc_hit, glm::vec3& geometric_normal, glm::vec3& shading_normal) const;
  // Starts loading what complete_hit will read that Embree did not (a sphere's material index),
  // so a packet's hits wait for their cache misses together, not one after another.
  void prefetch_hit(uint32_t geometry, uint32_t primitive) const {
    const GeometryRecord& g = geometries_[geometry];
    if (!g.material_index.empty()) __builtin_prefetch(g.material_index.data() + primitive);
    // A smooth mesh's hit reads its triangle's corner normals: the line a quarter of eyelight's
    // time on the bunny went to as a miss.
    if (!g.corner_normals.empty()) __builtin_prefetch(g.corner_normals.data() + primitive);
  }
  // Completes a hit on a dynamic object.
  void complete_dynamic_hit(const Ray& ray, const DynamicHit& dynamic_hit, SurfaceHit& hit) const;

  // The isosurfaces of volumes, in the scene's order (SceneState::isovalues).
  const std::vector<std::unique_ptr<Isosurface>>& volumes() const { return volumes_; }

  // The approximate soft-shadow method's occluders; null unless shadows.method is approximate.
  const PenumbraScene* penumbra() const { return penumbra_.get(); }
  const LightBeam& beam(size_t light) const { return beams_[light]; }

  // Background radiance for a ray that hits nothing.
  glm::vec3 background_radiance(glm::vec3 direction) const {
    return background.ambient ? ambient.at(direction) : background.color;
  }

  // An offset that lifts secondary-ray origins off a surface, relative to the scene's size.
  float ray_epsilon() const { return ray_epsilon_; }

 private:
  friend class SceneBuilder;
  Scene() = default;

  struct GeometryRecord {
    enum class Kind { spheres, triangles, user } kind = Kind::triangles;
    uint32_t material = 0;
    uint32_t object = 0;
    // Spheres whose material changes sphere by sphere: primitive i takes
    // material_table[material_index[i]]. Empty: every primitive takes `material`.
    std::vector<uint8_t> material_index;
    std::vector<uint32_t> material_table;
    std::vector<glm::uvec3> triangles;  // only for meshes with texture coordinates
    // Per triangle, its three corners' normals (util/oct_normal.h); empty: flat shading.
    std::vector<std::array<uint32_t, 3>> corner_normals;
    std::vector<glm::vec2> uvs;         // per vertex; empty: none
    bool textured = false;              // its material has a texture: hits need their uv
  };

  // The spheres' centres and radii, which Embree reads in place (shared buffers, no copy of a
  // crack's 560 MB); declared first so they outlive the device and scene.
  std::vector<std::vector<glm::vec4>> sphere_buffers_;
  std::vector<std::unique_ptr<SphereGroups>> grouped_spheres_;  // user geometries over some of them
  embree::Device device_;
  embree::Scene rtc_scene_;
  std::vector<GeometryRecord> geometries_;  // indexed by Embree geometry id
  std::unique_ptr<PenumbraScene> penumbra_;
  std::vector<std::unique_ptr<SplineSurfaces>> splines_;  // the user geometries' data
  std::vector<std::unique_ptr<Isosurface>> volumes_;
  std::vector<LightBeam> beams_;  // one per light
  Bounds bounds_;
  size_t object_count_ = 0;
  size_t primitive_count_ = 0;
  float ray_epsilon_ = 1e-4f;
};

// Builds a Scene: the loader (or a test) sets the shadow settings, adds objects, then finish()
// commits the BVH.
class SceneBuilder {
 public:
  SceneBuilder();

  Scene& scene() { return scene_; }

  // Spheres as (center, radius); all share one material and object id. Returns the object id.
  uint32_t add_spheres(std::vector<glm::vec4> spheres, uint32_t material);
  // Spheres made in runs (each filled in place by its own thread, Embree reads each where it
  // lies), one object; sphere i of a run takes materials[run.material_index[i]], or materials[0]
  // where material_index is empty. Returns the object id.
  struct SphereRun {
    std::vector<glm::vec4> spheres;
    std::vector<uint8_t> material_index;
    // Every eight spheres from the first are neighbours in space (the crack's blocks, a set on
    // a Morton curve): where they also fill their boxes (SphereGroups::kLeastFill), Embree
    // builds its BVH over the eights (SphereGroups), in a third of the time its own spheres
    // take, and traces them faster. Other spheres stay Embree's own, each in its own box.
    bool neighbours_by_eight = false;
  };
  uint32_t add_spheres(std::vector<SphereRun> runs, const std::vector<uint32_t>& materials);
  // A triangle mesh; normals and uvs empty or one per vertex. Returns the object id.
  uint32_t add_triangles(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                         const std::vector<glm::vec3>& normals, uint32_t material,
                         const std::vector<glm::vec2>& uvs = {});
  // Spline surfaces as rational Bezier patches, subdivided `depth` times (section 3.3): one
  // object. Returns the object id.
  uint32_t add_splines(std::vector<BezierPatch> patches, int depth, uint32_t material);
  // The isosurface of a volume (one object); at most kMaxVolumes per scene. Returns the object id.
  uint32_t add_isosurface(std::unique_ptr<Isosurface> volume, uint32_t material);
  size_t volume_count() const { return scene_.volumes_.size(); }
  // A moving sphere, outside the BVH; its object id is set here and returned.
  uint32_t add_dynamic(BouncingSphere sphere);

  RTCDevice device() const { return scene_.device_.get(); }

  // The occluders the approximate method's BVHs will hold, each soft light's levels over all of
  // them (none under the other methods): what finish() is about to build, for the scene budget.
  size_t penumbra_spheres() const {
    size_t n = 0;
    for (const auto& group : sphere_groups_) n += group.size();
    return n;
  }
  size_t penumbra_triangles() const {
    size_t n = 0;
    for (const auto& group : triangle_groups_) n += group.second.size();
    return n;
  }

  // Builds the BVH, and the occluders of the approximate shadows and the beams the scene's
  // shadow settings ask for.
  Scene finish();

 private:
  Scene scene_;
  std::vector<embree::Geometry> hard_occluders_;  // spline geometries, for the penumbra BVH too
  // Copies of the static occluders, for the approximate method's own BVH (kept only when the
  // scene uses it, which is why shadows must be set before objects are added).
  bool recorded_for_penumbra_ = true;
  size_t bvh_primitives_ = 0;  // what Embree's builder sorts: a group of spheres is one
  std::vector<std::vector<glm::vec4>> sphere_groups_;
  std::vector<std::pair<std::vector<glm::vec3>, std::vector<glm::uvec3>>> triangle_groups_;
};

}  // namespace frameless
