#include "scene/scene.h"

#include "scene/emitter_light.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/geometric.hpp>
#include <numbers>

#include "embree/ray_fields.h"
#include "scene/bezier_patch.h"
#include "scene/isosurface.h"
#include "scene/sphere_groups.h"
#include "scene/spline_geometry.h"
#include "util/check.h"
#include "util/oct_normal.h"
#include "util/progress.h"
#include "util/orthonormal_basis.h"
#include "util/user_error.h"

namespace frameless {

void Bounds::extend(glm::vec3 p) {
  lower = glm::min(lower, p);
  upper = glm::max(upper, p);
}

void Bounds::extend(const Bounds& b) {
  if (b.empty()) return;
  extend(b.lower);
  extend(b.upper);
}

const char* to_string(ShadowMethod method) {
  switch (method) {
    case ShadowMethod::hard: return "hard";
    case ShadowMethod::beam: return "beam";
    case ShadowMethod::approximate: return "approximate";
    case ShadowMethod::stochastic: return "stochastic";
  }
  return "?";
}

float Bounds::diagonal() const { return empty() ? 0.0f : glm::length(upper - lower); }

namespace {

constexpr size_t kCompactFrom = 10'000'000;  // BVH primitives: a scene this big builds its BVH compact

// Embree returns NULL buffers (and leaves an error) when it cannot allocate: the scene is too big
// for this machine, which the user can change, so it is a one-line user error, not a crash.
[[noreturn]] void throw_embree_error(RTCError e, const std::string& what) {
  throw UserError(fmt::format("Embree could not make {}: {}", what,
                              e == RTC_ERROR_OUT_OF_MEMORY ? "out of memory" : "error " + std::to_string(int(e))));
}

}  // namespace

SceneBuilder::SceneBuilder() {
  scene_.device_ = embree::make_device();
  scene_.rtc_scene_ = embree::Scene(rtcNewScene(scene_.device_.get()));
  rtcSetSceneBuildQuality(scene_.rtc_scene_.get(), RTC_BUILD_QUALITY_HIGH);
}

uint32_t SceneBuilder::add_spheres(std::vector<glm::vec4> spheres, uint32_t material) {
  std::vector<SphereRun> runs;
  runs.push_back({std::move(spheres), {}});
  return add_spheres(std::move(runs), {material});
}

uint32_t SceneBuilder::add_spheres(std::vector<SphereRun> runs, const std::vector<uint32_t>& materials) {
  FRAMELESS_CHECK(!runs.empty() && !materials.empty() && materials.size() <= 256);
  const uint32_t object = uint32_t(scene_.object_count_++);
  for (SphereRun& run : runs) {
    std::vector<glm::vec4>& spheres = run.spheres;
    FRAMELESS_CHECK(!spheres.empty());
    FRAMELESS_CHECK(run.material_index.empty() || run.material_index.size() == spheres.size());
    // Branch-free, so it vectorises: 35 million spheres pass here.
    glm::vec4 lower(HUGE_VALF), upper(-HUGE_VALF);
    for (const glm::vec4& s : spheres) {
      const glm::vec4 r(s.w, s.w, s.w, 0.0f);
      lower = glm::min(lower, s - r);
      upper = glm::max(upper, s + r);
    }
    scene_.bounds_.extend(glm::vec3(lower));
    scene_.bounds_.extend(glm::vec3(upper));
    if (scene_.shadows.method == ShadowMethod::approximate) sphere_groups_.push_back(spheres);
    const size_t count = spheres.size();
    const glm::vec4* points = scene_.sphere_buffers_.emplace_back(std::move(spheres)).data();
    embree::Geometry geometry;
    if (run.neighbours_by_eight && SphereGroups::fill_of_boxes(points, count) >= SphereGroups::kLeastFill) {
      const SphereGroups& groups = *scene_.grouped_spheres_.emplace_back(std::make_unique<SphereGroups>(points, count));
      geometry = embree::Geometry(groups.make_geometry(scene_.device_.get()));
      bvh_primitives_ += groups.group_count();
    } else {
      geometry = embree::Geometry(rtcNewGeometry(scene_.device_.get(), RTC_GEOMETRY_TYPE_SPHERE_POINT));
      rtcSetSharedGeometryBuffer(geometry.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, points, 0,
                                 sizeof(glm::vec4), count);
      rtcCommitGeometry(geometry.get());
      bvh_primitives_ += count;
    }
    if (RTCError e = rtcGetDeviceError(scene_.device_.get()); e != RTC_ERROR_NONE)
      throw_embree_error(e, fmt::format("{} spheres", count));
    uint32_t id = rtcAttachGeometry(scene_.rtc_scene_.get(), geometry.get());
    FRAMELESS_CHECK(id == scene_.geometries_.size());
    Scene::GeometryRecord record{.kind = Scene::GeometryRecord::Kind::spheres, .material = materials[0], .object = object};
    if (!run.material_index.empty()) {
      // One pass that vectorises (35 million bytes for a crack), one check.
      FRAMELESS_CHECK(*std::max_element(run.material_index.begin(), run.material_index.end()) < materials.size());
      record.material_index = std::move(run.material_index);
      record.material_table = materials;
    }
    scene_.geometries_.push_back(std::move(record));
    scene_.primitive_count_ += count;
  }
  recorded_for_penumbra_ = recorded_for_penumbra_ && scene_.shadows.method == ShadowMethod::approximate;
  return object;
}

uint32_t SceneBuilder::add_triangles(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                                     const std::vector<glm::vec3>& normals, uint32_t material,
                                     const std::vector<glm::vec2>& uvs) {
  FRAMELESS_CHECK(!vertices.empty() && !triangles.empty());
  FRAMELESS_CHECK(normals.empty() || normals.size() == vertices.size());
  FRAMELESS_CHECK(uvs.empty() || uvs.size() == vertices.size());
  embree::Geometry geometry(rtcNewGeometry(scene_.device_.get(), RTC_GEOMETRY_TYPE_TRIANGLE));
  // Embree reads vertices with 16-byte loads, so the buffer gets one float of padding.
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(geometry.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                        3 * sizeof(float), vertices.size() + 1));
  auto* t = static_cast<glm::uvec3*>(rtcSetNewGeometryBuffer(geometry.get(), RTC_BUFFER_TYPE_INDEX, 0,
                                                             RTC_FORMAT_UINT3, sizeof(glm::uvec3), triangles.size()));
  if (!v || !t) throw_embree_error(rtcGetDeviceError(scene_.device_.get()), fmt::format("{} triangles", triangles.size()));
  std::memcpy(v, vertices.data(), vertices.size() * sizeof(glm::vec3));
  std::memcpy(t, triangles.data(), triangles.size() * sizeof(glm::uvec3));
  for (const glm::vec3& p : vertices) scene_.bounds_.extend(p);
  rtcCommitGeometry(geometry.get());
  uint32_t id = rtcAttachGeometry(scene_.rtc_scene_.get(), geometry.get());
  FRAMELESS_CHECK(id == scene_.geometries_.size());
  uint32_t object = uint32_t(scene_.object_count_++);
  Scene::GeometryRecord record{.kind = Scene::GeometryRecord::Kind::triangles, .material = material, .object = object};
  if (!normals.empty()) {
    record.corner_normals.reserve(triangles.size());
    for (const glm::uvec3& tri : triangles)
      record.corner_normals.push_back(
          {encode_oct_normal(normals[tri.x]), encode_oct_normal(normals[tri.y]), encode_oct_normal(normals[tri.z])});
  }
  if (!uvs.empty()) {
    record.triangles = triangles;
    record.uvs = uvs;
  }
  scene_.geometries_.push_back(std::move(record));
  scene_.primitive_count_ += triangles.size();
  bvh_primitives_ += triangles.size();
  if (scene_.shadows.method == ShadowMethod::approximate) triangle_groups_.emplace_back(vertices, triangles);
  recorded_for_penumbra_ = recorded_for_penumbra_ && scene_.shadows.method == ShadowMethod::approximate;
  return object;
}

Scene::~Scene() = default;
Scene::Scene(Scene&&) noexcept = default;
Scene& Scene::operator=(Scene&&) noexcept = default;

uint32_t SceneBuilder::add_splines(std::vector<BezierPatch> patches, int depth, uint32_t material) {
  FRAMELESS_CHECK(!patches.empty());
  auto surfaces = std::make_unique<SplineSurfaces>(std::move(patches), depth);
  embree::Geometry geometry(surfaces->make_geometry(scene_.device_.get()));
  for (size_t i = 0; i < surfaces->patch_count(); ++i) scene_.bounds_.extend(surfaces->patch_bounds(i));
  uint32_t id = rtcAttachGeometry(scene_.rtc_scene_.get(), geometry.get());
  FRAMELESS_CHECK(id == scene_.geometries_.size());
  uint32_t object = uint32_t(scene_.object_count_++);
  scene_.geometries_.push_back({.kind = Scene::GeometryRecord::Kind::user, .material = material, .object = object});
  scene_.primitive_count_ += surfaces->patch_count();
  bvh_primitives_ += surfaces->patch_count();
  scene_.splines_.push_back(std::move(surfaces));
  hard_occluders_.push_back(std::move(geometry));
  return object;
}

uint32_t SceneBuilder::add_isosurface(std::unique_ptr<Isosurface> volume, uint32_t material) {
  FRAMELESS_CHECK(scene_.volumes_.size() < kMaxVolumes && volume->index() == scene_.volumes_.size());
  embree::Geometry geometry(volume->make_geometry(scene_.device_.get()));
  scene_.bounds_.extend(volume->bounds());
  uint32_t id = rtcAttachGeometry(scene_.rtc_scene_.get(), geometry.get());
  FRAMELESS_CHECK(id == scene_.geometries_.size());
  uint32_t object = uint32_t(scene_.object_count_++);
  scene_.geometries_.push_back({.kind = Scene::GeometryRecord::Kind::user, .material = material, .object = object});
  scene_.primitive_count_ += 1;
  bvh_primitives_ += 1;
  scene_.volumes_.push_back(std::move(volume));
  hard_occluders_.push_back(std::move(geometry));
  return object;
}

uint32_t SceneBuilder::add_dynamic(BouncingSphere sphere) {
  sphere.object = uint32_t(scene_.object_count_++);
  scene_.dynamic.add(sphere);
  // The whole path of the ball belongs to the scene's extent.
  scene_.bounds_.extend(sphere.rest - glm::vec3(sphere.radius));
  scene_.bounds_.extend(sphere.rest + sphere.peak * sphere.up + glm::vec3(sphere.radius));
  return sphere.object;
}

namespace {

LightBeam make_beam(const Light& light, const Bounds& bounds, int rays) {
  LightBeam beam;
  // Vogel's spiral: n points spread evenly over the unit disc for any n.
  const float golden_angle = std::numbers::pi_v<float> * (3.0f - std::sqrt(5.0f));
  for (int i = 0; i < rays; ++i) {
    float r = std::sqrt((float(i) + 0.5f) / float(rays)), a = float(i) * golden_angle;
    beam.disc.emplace_back(r * std::cos(a), r * std::sin(a));
  }
  // An emitter: points on its own surface, the same for every shaded point.
  if (light.emitter) {
    beam.fixed = true;
    beam.points = light.emitter->spread_points(rays);
    return beam;
  }
  if (bounds.empty()) return beam;
  // Far: every point of the scene sees the light within about 5 degrees of one direction, so
  // one disc, facing the scene's centre, serves all of them.
  glm::vec3 axis = light.position - bounds.center();
  float distance = glm::length(axis);
  if (!(distance > 0.0f) || 0.5f * bounds.diagonal() > 0.09f * distance) return beam;
  axis /= distance;
  const auto [u, w] = orthonormal_basis(axis);
  beam.fixed = true;
  for (glm::vec2 d : beam.disc) beam.points.push_back(light.position + light.radius * (d.x * u + d.y * w));
  return beam;
}

}  // namespace

namespace {

// Embree's build progress (a fraction, from its build threads) into a progress task.
bool report_build(void* task, double fraction) {
  auto* t = static_cast<progress::Task*>(task);
  t->set(uint64_t(std::clamp(fraction, 0.0, 1.0) * 1000.0));
  return true;  // never cancel
}

}  // namespace

Scene SceneBuilder::finish() {
  {
    // Embree's compact layout built 35 million of its own spheres in 6.0 s instead of 6.4, and
    // traced them as fast; below this size neither is measurable. (A crack's 4.4 million groups
    // stay below it: two runs with the flag read 18.8 and 18.1 frames/s full shading, without it
    // 21.1 and 18.8.)
    if (bvh_primitives_ >= kCompactFrom) rtcSetSceneFlags(scene_.rtc_scene_.get(), RTC_SCENE_FLAG_COMPACT);
    // What the user loaded, and what Embree sorts where that differs (spheres grouped by eight).
    const std::string boxes =
        bvh_primitives_ == scene_.primitive_count_ ? "" : fmt::format(" in {} boxes", bvh_primitives_);
    progress::Task task(fmt::format("BVH of {} primitives{}", scene_.primitive_count_, boxes), 1000, "");
    rtcSetSceneProgressMonitorFunction(scene_.rtc_scene_.get(), report_build, &task);
    rtcCommitScene(scene_.rtc_scene_.get());
    rtcSetSceneProgressMonitorFunction(scene_.rtc_scene_.get(), nullptr, nullptr);
  }
  if (RTCError e = rtcGetDeviceError(scene_.device_.get()); e != RTC_ERROR_NONE) throw_embree_error(e, "the scene's BVH");
  for (Scene::GeometryRecord& g : scene_.geometries_) {
    auto textured = [&](uint32_t material) {
      return std::visit([](const auto& m) { return m.texture >= 0; }, scene_.materials.at(material));
    };
    g.textured = std::ranges::any_of(g.material_table, textured) || textured(g.material);
  }
  float extent = scene_.bounds_.empty() ? 1.0f : scene_.bounds_.diagonal();
  float magnitude = scene_.bounds_.empty()
                        ? 1.0f
                        : glm::max(glm::length(scene_.bounds_.lower), glm::length(scene_.bounds_.upper));
  // Large enough to clear float rounding of hit points far from the origin, small enough to
  // keep contact shadows: relative to the scene's size and its distance from the origin.
  scene_.ray_epsilon_ = 2e-5f * glm::max(extent, magnitude) + 1e-6f;
  for (const Light& light : scene_.lights)
    scene_.beams_.push_back(make_beam(light, scene_.bounds_, scene_.shadows.beam_rays));
  if (scene_.shadows.method == ShadowMethod::approximate) {
    FRAMELESS_CHECK(recorded_for_penumbra_);  // the method was set after objects were added
    std::vector<PenumbraScene::Light> lights;
    for (const Light& light : scene_.lights) lights.push_back({light.position, light.radius});
    scene_.penumbra_ = std::make_unique<PenumbraScene>(scene_.device_.get(), std::move(lights), scene_.ray_epsilon_);
    for (auto& spheres : sphere_groups_) scene_.penumbra_->add_spheres(std::move(spheres));
    for (auto& [vertices, triangles] : triangle_groups_)
      scene_.penumbra_->add_triangles(std::move(vertices), std::move(triangles));
    for (const embree::Geometry& g : hard_occluders_) scene_.penumbra_->add_hard_occluder(g.get());
    scene_.penumbra_->commit();
  }
  sphere_groups_.clear();
  triangle_groups_.clear();
  hard_occluders_.clear();
  return std::move(scene_);
}

bool Scene::intersect(const Ray& ray, float t_min, float t_max, SurfaceHit& hit, const SceneState& state) const {
  TraceContext context(&state);
  RTCRayHit rh = embree::single_ray_hit(ray.origin, ray.direction, t_min, t_max);
  rtcIntersect1(rtc_scene_.get(), &context.rtc, &rh);
  float t_far = rh.ray.tfar;
  DynamicHit moving;
  if (!dynamic.empty() && dynamic.intersect(ray.origin, ray.direction, t_min, t_far, state.time, moving)) {
    complete_dynamic_hit(ray, moving, hit);
    return true;
  }
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return false;
  complete_hit(ray, rh.hit, rh.ray.tfar, hit);
  return true;
}

void Scene::complete_dynamic_hit(const Ray& ray, const DynamicHit& moving, SurfaceHit& hit) const {
  hit.t = moving.t;
  hit.point = ray.origin + moving.t * ray.direction;
  hit.geometric_normal = hit.shading_normal = moving.normal;
  hit.uv = glm::vec2(0.0f);
  hit.material = moving.material;
  hit.object = moving.object;
}

uint32_t Scene::complete_normals(const RTCHit& rtc_hit, glm::vec3& geometric_normal, glm::vec3& shading_normal) const {
  const GeometryRecord& g = geometries_[rtc_hit.geomID];
  geometric_normal = glm::normalize(glm::vec3(rtc_hit.Ng_x, rtc_hit.Ng_y, rtc_hit.Ng_z));
  shading_normal = geometric_normal;
  if (!g.corner_normals.empty()) {
    const std::array<uint32_t, 3>& corners = g.corner_normals[rtc_hit.primID];
    glm::vec3 n = (1.0f - rtc_hit.u - rtc_hit.v) * decode_oct_normal(corners[0]) +
                  rtc_hit.u * decode_oct_normal(corners[1]) + rtc_hit.v * decode_oct_normal(corners[2]);
    float len = glm::length(n);
    if (len > 0.0f) {
      n /= len;
      // Interpolated normals may point to the other side near silhouettes; keep them on the
      // geometric side so front/back decisions agree.
      shading_normal = glm::dot(n, geometric_normal) < 0.0f ? -n : n;
    }
  }
  return g.object;
}

void Scene::complete_hit(const Ray& ray, const RTCHit& rtc_hit, float t, SurfaceHit& hit) const {
  const GeometryRecord& g = geometries_[rtc_hit.geomID];
  hit.t = t;
  hit.point = ray.origin + t * ray.direction;
  complete_normals(rtc_hit, hit.geometric_normal, hit.shading_normal);
  hit.uv = glm::vec2(rtc_hit.u, rtc_hit.v);
  if (!g.textured) {
    // Nothing will look the uv up: spare the trigonometry.
  } else if (g.kind == GeometryRecord::Kind::spheres) {
    // Longitude and latitude around the y axis, so an image wraps a sphere like a globe.
    const glm::vec3& n = hit.geometric_normal;
    hit.uv = {0.5f + std::atan2(n.z, n.x) / (2.0f * std::numbers::pi_v<float>),
              std::acos(glm::clamp(n.y, -1.0f, 1.0f)) / std::numbers::pi_v<float>};
  } else if (!g.uvs.empty()) {
    const glm::uvec3& tri = g.triangles[rtc_hit.primID];
    hit.uv = (1.0f - rtc_hit.u - rtc_hit.v) * g.uvs[tri.x] + rtc_hit.u * g.uvs[tri.y] + rtc_hit.v * g.uvs[tri.z];
  }
  hit.material = g.material_index.empty() ? g.material : g.material_table[g.material_index[rtc_hit.primID]];
  hit.object = g.object;
}

bool Scene::occluded(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, const SceneState& state) const {
  if (!dynamic.empty() && dynamic.occluded(origin, direction, t_min, t_max, state.time)) return true;
  TraceContext context(&state);
  RTCRay r = embree::single_ray(origin, direction, t_min, t_max);
  rtcOccluded1(rtc_scene_.get(), &context.rtc, &r);
  return r.tfar < 0.0f;
}

}  // namespace frameless
