#include "scene/penumbra_scene.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <numbers>
#include <optional>

#include "embree/single_ray.h"
#include "util/check.h"
#include "util/orthonormal_basis.h"

namespace frameless {

float disc_visible_fraction(float a) {
  if (a <= -1.0f) return 0.0f;
  if (a >= 1.0f) return 1.0f;
  return 0.5f + (a * std::sqrt(1.0f - a * a) + std::asin(a)) / std::numbers::pi_v<float>;
}

float sphere_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, glm::vec3 c, float r) {
  glm::vec3 oc = c - p;
  // The segment's point nearest the centre: where the ray passes it, or an end of the segment
  // (a point on the sphere itself, its ray leaving, is nearest at the start and not shadowed).
  float t = std::clamp(glm::dot(oc, l), t_min, D);
  float miss = glm::length(oc - t * l) - r;  // > 0: the segment passes outside
  return penumbra_visibility(miss, R * t / D);
}

struct PenumbraScene::Spheres {
  std::vector<glm::vec4> spheres;
};

// One mesh's silhouette as one light's centre sees it.
struct PenumbraScene::Edges {
  uint32_t slot;  // the mesh's terms in a query
  std::vector<Segment> segments;
};

namespace {

struct Query {
  TraceContext context;  // first, so Embree's pointer is the query's (and hard occluders read it)
  glm::vec3 p, l;
  glm::vec3 bu, bw;  // an orthonormal basis across l
  float D, R, t_min;
  float visible;  // the minimum over spheres so far
  // Per mesh (the last slot shared by meshes past it): its silhouette terms so far.
  static constexpr size_t kMeshSlots = 16;
  std::array<SilhouetteTerms, kMeshSlots> meshes;
  uint32_t meshes_touched = 0;  // slots in use: [0, meshes_touched)
};

template <typename Group>
const Group& group_of(const void* user) {
  return *static_cast<const Group*>(static_cast<const PenumbraScene::LevelUser*>(user)->group);
}
float grow_of(const void* user) { return static_cast<const PenumbraScene::LevelUser*>(user)->grow; }

constexpr float kLevelRatio = 0.5f;  // between the ends of consecutive segments

void stop(const RTCOccludedFunctionNArguments* args, unsigned i) { RTCRayN_tfar(args->ray, args->N, i) = -HUGE_VALF; }

void ignore_intersect(const RTCIntersectFunctionNArguments*) {}

// A group of at most this many primitives is boxed primitive by primitive (a floor's four border
// edges), a larger one as one box.
constexpr size_t kBoxedOneByOne = 8;

// Whether p + t l for t in [t0, t1] meets the box; inverse = 1 / l.
bool segment_meets(glm::vec3 p, glm::vec3 inverse, float t0, float t1, glm::vec3 lower, glm::vec3 upper) {
  for (int a = 0; a < 3; ++a) {
    float near = (lower[a] - p[a]) * inverse[a], far = (upper[a] - p[a]) * inverse[a];
    if (near > far) std::swap(near, far);
    // l[a] == 0: inf or nan; nan (p on a face) fails neither comparison below, so it meets.
    if (near > t0) t0 = near;
    if (far < t1) t1 = far;
    if (t0 > t1) return false;
  }
  return true;
}

}  // namespace

PenumbraScene::PenumbraScene(RTCDevice device, std::vector<Light> lights, float ray_epsilon)
    : device_(device), lights_(std::move(lights)), grow_(0.0f), epsilon_(ray_epsilon) {
  for (const Light& light : lights_) grow_ = std::max(grow_, light.radius);
}

PenumbraScene::~PenumbraScene() = default;

void PenumbraScene::add_spheres(std::vector<glm::vec4> spheres) {
  const size_t count = spheres.size();
  auto group = std::make_unique<Spheres>(Spheres{std::move(spheres)});
  attach(
      group.get(), count,
      [](const RTCBoundsFunctionArguments* args) {
        const Spheres& s = group_of<Spheres>(args->geometryUserPtr);
        glm::vec4 c = s.spheres[args->primID];
        float r = c.w + grow_of(args->geometryUserPtr);
        *args->bounds_o = {c.x - r, c.y - r, c.z - r, 0.0f, c.x + r, c.y + r, c.z + r, 0.0f};
      },
      [](const RTCOccludedFunctionNArguments* args) {
        auto* q = reinterpret_cast<Query*>(args->context);
        const Spheres& s = group_of<Spheres>(args->geometryUserPtr);
        glm::vec4 c = s.spheres[args->primID];
        for (unsigned i = 0; i < args->N; ++i) {
          if (args->valid[i] == 0) continue;
          float v = sphere_penumbra(q->p, q->l, q->t_min, q->D, q->R, glm::vec3(c), c.w);
          q->visible = std::min(q->visible, v);
          if (q->visible <= 0.0f) stop(args, i);
        }
      },
      -1);
  spheres_.push_back(std::move(group));
}

void PenumbraScene::add_triangles(std::vector<glm::vec3> vertices, std::vector<glm::uvec3> triangles) {
  const uint32_t slot = uint32_t(std::min(mesh_count_++, Query::kMeshSlots - 1));
  // The triangles themselves, for the hard part: does the ray pass through the mesh. One scene
  // per slot, so each answers at its first hit.
  if (mesh_scenes_.size() <= slot) mesh_scenes_.emplace_back(rtcNewScene(device_));
  {
    embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE));
    auto* v = static_cast<glm::vec3*>(
        rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, sizeof(glm::vec3), vertices.size()));
    auto* t = static_cast<glm::uvec3*>(rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               sizeof(glm::uvec3), triangles.size()));
    std::copy(vertices.begin(), vertices.end(), v);
    std::copy(triangles.begin(), triangles.end(), t);
    rtcCommitGeometry(g.get());
    rtcAttachGeometry(mesh_scenes_[slot].get(), g.get());
  }
  // The silhouette as each light's centre sees it; the levels grow boxes around its edges.
  const std::vector<MeshEdge> edges = mesh_edges(vertices, triangles);
  std::vector<float> sizes;
  const size_t step = std::max<size_t>(1, edges.size() / 4096);
  for (size_t i = 0; i < edges.size(); i += step) sizes.push_back(glm::length(vertices[edges[i].b] - vertices[edges[i].a]));
  for (size_t light = 0; light < lights_.size(); ++light) {
    if (!(lights_[light].radius > 0.0f)) continue;
    auto group = std::make_unique<Edges>(Edges{slot, silhouette_segments(vertices, triangles, edges, lights_[light].centre)});
    const size_t count = group->segments.size();
    attach(
        group.get(), count,
        [](const RTCBoundsFunctionArguments* args) {
          const Segment& e = group_of<Edges>(args->geometryUserPtr).segments[args->primID];
          const float grow = grow_of(args->geometryUserPtr);
          const glm::vec3 lo = glm::min(e[0], e[1]) - grow, hi = glm::max(e[0], e[1]) + grow;
          *args->bounds_o = {lo.x, lo.y, lo.z, 0.0f, hi.x, hi.y, hi.z, 0.0f};
        },
        [](const RTCOccludedFunctionNArguments* args) {
          auto* q = reinterpret_cast<Query*>(args->context);
          const Edges& m = group_of<Edges>(args->geometryUserPtr);
          const Segment& e = m.segments[args->primID];
          q->meshes_touched = std::max(q->meshes_touched, m.slot + 1);
          for (unsigned i = 0; i < args->N; ++i)
            if (args->valid[i] != 0) add_edge_term(q->p, q->l, q->bu, q->bw, q->t_min, q->D, q->R, e[0], e[1], q->meshes[m.slot]);
        },
        int(light), sizes);
    edges_.push_back(std::move(group));
  }
}

void PenumbraScene::attach(const void* group, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded,
                           int light, const std::vector<float>& sizes) {
  if (count == 0) return;
  pending_.push_back({group, count, bounds, occluded, light});
  if (!sizes.empty()) {
    sizes_.insert(sizes_.end(), sizes.begin(), sizes.end());
    return;
  }
  // A sample of the primitives' sizes, their boxes as the levels' callbacks make them ungrown.
  LevelUser ungrown{group, 0.0f};
  const size_t step = std::max<size_t>(1, count / 4096);
  for (size_t i = 0; i < count; i += step) {
    RTCBounds b;
    RTCBoundsFunctionArguments args{&ungrown, unsigned(i), 0, &b};
    bounds(&args);
    sizes_.push_back(glm::length(glm::vec3(b.upper_x - b.lower_x, b.upper_y - b.lower_y, b.upper_z - b.lower_z)));
  }
}

void PenumbraScene::add_hard_occluder(RTCGeometry geometry) { hard_occluders_.push_back(geometry); }

void PenumbraScene::commit() {
  float size = grow_;
  if (!sizes_.empty()) {
    std::nth_element(sizes_.begin(), sizes_.begin() + ptrdiff_t(sizes_.size() / 2), sizes_.end());
    size = sizes_[sizes_.size() / 2];
  }
  const float smallest = std::clamp(grow_ > 0.0f ? 0.25f * size / grow_ : 1.0f, 1.0f / 1024.0f, 1.0f);
  std::vector<float> fractions = {1.0f};
  while (fractions.back() * kLevelRatio >= smallest)
    fractions.push_back(fractions.back() * kLevelRatio);
  std::reverse(fractions.begin(), fractions.end());
  levels_.resize(lights_.size());
  // Each group's primitives' union, ungrown (grown by g it is the union of the boxes grown by g).
  std::vector<Box> unions;
  for (const Pending& p : pending_) {
    Box u{glm::vec3(HUGE_VALF), glm::vec3(-HUGE_VALF)};
    LevelUser ungrown{p.group, 0.0f};
    for (size_t i = 0; i < p.count; ++i) {
      RTCBounds b;
      RTCBoundsFunctionArguments args{&ungrown, unsigned(i), 0, &b};
      p.bounds(&args);
      u.lower = glm::min(u.lower, glm::vec3(b.lower_x, b.lower_y, b.lower_z));
      u.upper = glm::max(u.upper, glm::vec3(b.upper_x, b.upper_y, b.upper_z));
    }
    unions.push_back(u);
  }
  // The hard occluders (spline surfaces) answer for themselves, ungrown: their bounds as a scene's.
  std::optional<Box> hard_box;
  if (!hard_occluders_.empty()) {
    embree::Scene hard(rtcNewScene(device_));
    for (RTCGeometry g : hard_occluders_) rtcAttachGeometry(hard.get(), g);
    rtcCommitScene(hard.get());
    RTCBounds b;
    rtcGetSceneBounds(hard.get(), &b);
    hard_box = Box{{b.lower_x, b.lower_y, b.lower_z}, {b.upper_x, b.upper_y, b.upper_z}};
  }
  for (float fraction : fractions) {
    std::vector<RTCScene> scenes(lights_.size(), nullptr);
    for (size_t light = 0; light < lights_.size(); ++light) {
      if (!(lights_[light].radius > 0.0f)) continue;
      scenes[light] = levels_[light].emplace_back(Level{fraction, embree::Scene(rtcNewScene(device_))}).scene.get();
    }
    // A geometry of every light's (spheres) is one geometry in all their levels.
    for (size_t k = 0; k < pending_.size(); ++k) {
      const Pending& p = pending_[k];
      level_users_.push_back(std::make_unique<LevelUser>(LevelUser{p.group, fraction * grow_}));
      std::vector<Box> boxes;
      if (p.count <= kBoxedOneByOne) {
        for (size_t i = 0; i < p.count; ++i) {
          RTCBounds b;
          RTCBoundsFunctionArguments args{level_users_.back().get(), unsigned(i), 0, &b};
          p.bounds(&args);
          boxes.push_back({{b.lower_x, b.lower_y, b.lower_z}, {b.upper_x, b.upper_y, b.upper_z}});
        }
      } else {
        boxes.push_back({unions[k].lower - fraction * grow_, unions[k].upper + fraction * grow_});
      }
      for (size_t light = 0; light < lights_.size(); ++light)
        if (scenes[light] && (p.light < 0 || size_t(p.light) == light))
          levels_[light].back().boxes.insert(levels_[light].back().boxes.end(), boxes.begin(), boxes.end());
      embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER));
      rtcSetGeometryUserPrimitiveCount(g.get(), unsigned(p.count));
      rtcSetGeometryUserData(g.get(), level_users_.back().get());
      rtcSetGeometryBoundsFunction(g.get(), p.bounds, nullptr);
      rtcSetGeometryIntersectFunction(g.get(), ignore_intersect);  // only occlusion queries come here
      rtcSetGeometryOccludedFunction(g.get(), p.occluded);
      rtcCommitGeometry(g.get());
      for (size_t light = 0; light < lights_.size(); ++light)
        if (scenes[light] && (p.light < 0 || size_t(p.light) == light)) rtcAttachGeometry(scenes[light], g.get());
    }
    for (size_t light = 0; light < lights_.size(); ++light) {
      if (!scenes[light]) continue;
      // A hard occluder answers for the part of the ray it is asked about: each segment.
      for (RTCGeometry g : hard_occluders_) rtcAttachGeometry(scenes[light], g);
      if (hard_box) levels_[light].back().boxes.push_back(*hard_box);
      rtcCommitScene(scenes[light]);
    }
  }
  for (const embree::Scene& scene : mesh_scenes_) rtcCommitScene(scene.get());
  pending_.clear();
  sizes_ = {};
}

float PenumbraScene::visibility(glm::vec3 p, glm::vec3 l, float D, size_t light, const SceneState& state) const {
  Query q;
  q.context.state = &state;
  q.p = p;
  q.l = l;
  const Basis basis = orthonormal_basis(l);
  q.bu = basis.u;
  q.bw = basis.w;
  q.D = D;
  q.R = lights_[light].radius;
  q.t_min = epsilon_;
  q.visible = 1.0f;
  // Each segment against the level grown for it; every occluder's term is computed over the
  // whole ray, so one found in two segments counts once (the minimum).
  const glm::vec3 inverse = 1.0f / l;
  float t_begin = 0.0f;
  for (const Level& level : levels_[light]) {
    const float t_end = level.fraction * D;
    if (std::any_of(level.boxes.begin(), level.boxes.end(),
                    [&](const Box& b) { return segment_meets(p, inverse, t_begin, t_end, b.lower, b.upper); })) {
      RTCRay r = embree::single_ray(p, l, t_begin, t_end);
      rtcOccluded1(level.scene.get(), &q.context.rtc, &r);
      if (r.tfar < 0.0f || q.visible <= 0.0f) return 0.0f;
    }
    t_begin = t_end;
  }
  uint32_t blocked = 0;  // bit per slot: the ray passes through one of its meshes
  for (size_t slot = 0; slot < mesh_scenes_.size(); ++slot) {
    RTCRay r = embree::single_ray(p, l, q.t_min, D);
    rtcOccluded1(mesh_scenes_[slot].get(), &q.context.rtc, &r);
    if (r.tfar < 0.0f) blocked |= 1u << slot;
  }
  float visible = q.visible;
  for (uint32_t i = 0; i < Query::kMeshSlots; ++i) {
    const bool touched = i < q.meshes_touched, hit = (blocked >> i) & 1u;
    if (!touched && !hit) continue;
    SilhouetteTerms& terms = q.meshes[i];
    terms.blocked = hit;
    if (hit && terms.nearest < 1.0f) {
      // The nearest candidate on the mesh's outline: a ray just past it gets by the mesh.
      terms.sort_candidates();
      terms.nearest = HUGE_VALF;
      for (int c = 0; c < terms.candidate_count; ++c) {
        const EscapeRay escape = escape_ray(p, l, D, terms.candidates[size_t(c)].beyond);
        if (!(escape.length > q.t_min)) continue;
        RTCRay r = embree::single_ray(p, escape.direction, q.t_min, escape.length);
        rtcOccluded1(mesh_scenes_[i].get(), &q.context.rtc, &r);
        if (r.tfar >= 0.0f) {
          terms.nearest = terms.candidates[size_t(c)].ratio;
          break;
        }
      }
    }
    visible = std::min(visible, terms.visibility());
  }
  return visible;
}

}  // namespace frameless
