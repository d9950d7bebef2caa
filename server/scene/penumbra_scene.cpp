#include "scene/penumbra_scene.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <numbers>
#include <optional>

#include "embree/ray_fields.h"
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

// One mesh's faces: per light, whether each is turned toward the light's centre.
struct PenumbraScene::Faces {
  uint32_t slot;
  std::vector<std::vector<bool>> toward;
};

// One mesh's silhouette as one light's centre sees it.
struct PenumbraScene::Edges {
  uint32_t slot;  // the mesh's terms in a query
  std::vector<Segment> segments;
  glm::vec3 centre;  // the light's
};

namespace {

struct Query {
  TraceContext context;  // first, so Embree's pointer is the query's (and hard occluders read it)
  glm::vec3 p, l;
  glm::vec3 bu, bw;  // an orthonormal basis across l
  float D, R, t_min;
  float t_begin, t_end;  // the segment of the ray the level being traversed answers for
  size_t light;
  bool counting = false;  // the meshes' faces count the layers the ray passes, not stop it
  float visible;  // the minimum over spheres so far
  unsigned candidates = 0;  // the spheres and silhouette edges the levels handed over
  // Per mesh (the last slot shared by meshes past it): its silhouette terms so far.
  static constexpr size_t kMeshSlots = 16;
  std::array<SilhouetteTerms, kMeshSlots> meshes;
  uint32_t near_slots = 0;  // bit per slot: an edge of its meshes crosses the light's disc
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

// Whether p + t l for t in [t0, t1] meets the box; inverse = 1 / l. Branchless: it runs for
// every box and level of every shadow ray. Where l[a] == 0 and p lies on a face, a slab's ends
// are nan, and min and max as written keep the other operand: that slab does not cut.
inline bool segment_meets(glm::vec3 p, glm::vec3 inverse, float t0, float t1, glm::vec3 lower, glm::vec3 upper) {
  const glm::vec3 a = (lower - p) * inverse, b = (upper - p) * inverse;
  for (int k = 0; k < 3; ++k) {
    const float near = b[k] < a[k] ? b[k] : a[k], far = a[k] < b[k] ? b[k] : a[k];
    t0 = t0 < near ? near : t0;
    t1 = far < t1 ? far : t1;
  }
  return t0 <= t1;
}

// At most this many of a light's boxes are kept per ray (those the whole ray meets at the top
// level's growth); past it every box is tried at every level.
constexpr size_t kNearBoxes = 32;

}  // namespace

PenumbraScene::PenumbraScene(RTCDevice device, std::vector<Light> lights, float ray_epsilon)
    : device_(device), lights_(std::move(lights)), epsilon_(ray_epsilon) {}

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
          ++q->candidates;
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
  // The triangles themselves, for the layers the ray to the centre passes: one scene per slot,
  // each of its geometries counting every face the ray meets, per light turned toward the
  // light's centre or away.
  if (mesh_scenes_.size() <= slot) {
    mesh_scenes_.emplace_back(rtcNewScene(device_));
    mesh_boxes_.push_back({glm::vec3(HUGE_VALF), glm::vec3(-HUGE_VALF)});
  }
  for (const glm::uvec3& t : triangles)
    for (int k = 0; k < 3; ++k) {
      mesh_boxes_[slot].lower = glm::min(mesh_boxes_[slot].lower, vertices[t[k]]);
      mesh_boxes_[slot].upper = glm::max(mesh_boxes_[slot].upper, vertices[t[k]]);
    }
  auto faces = std::make_unique<Faces>();
  faces->slot = slot;
  faces->toward.resize(lights_.size());
  for (size_t light = 0; light < lights_.size(); ++light)
    if (lights_[light].radius > 0.0f) faces->toward[light] = faces_toward(vertices, triangles, lights_[light].centre);
  {
    embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_TRIANGLE));
    auto* v = static_cast<glm::vec3*>(
        rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, sizeof(glm::vec3), vertices.size()));
    auto* t = static_cast<glm::uvec3*>(rtcSetNewGeometryBuffer(g.get(), RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               sizeof(glm::uvec3), triangles.size()));
    std::copy(vertices.begin(), vertices.end(), v);
    std::copy(triangles.begin(), triangles.end(), t);
    rtcSetGeometryUserData(g.get(), faces.get());
    rtcSetGeometryOccludedFilterFunction(g.get(), [](const RTCFilterFunctionNArguments* args) {
      auto* q = reinterpret_cast<Query*>(args->context);
      if (!q->counting) return;  // the first face met ends the traversal
      const Faces& m = *static_cast<const Faces*>(args->geometryUserPtr);
      const std::vector<bool>& toward = m.toward[q->light];
      SilhouetteTerms& terms = q->meshes[m.slot];
      for (unsigned i = 0; i < args->N; ++i) {
        if (args->valid[i] == 0) continue;
        if (toward[RTCHitN_primID(args->hit, args->N, i)])
          ++terms.front;
        else
          ++terms.back;
        args->valid[i] = 0;  // go on to the next face
      }
    });
    rtcCommitGeometry(g.get());
    rtcAttachGeometry(mesh_scenes_[slot].get(), g.get());
  }
  faces_.push_back(std::move(faces));
  // The silhouette as each light's centre sees it; the levels grow boxes around its edges.
  const std::vector<MeshEdge> edges = mesh_edges(vertices, triangles);
  std::vector<float> sizes;
  const size_t step = std::max<size_t>(1, edges.size() / 4096);
  for (size_t i = 0; i < edges.size(); i += step) sizes.push_back(glm::length(vertices[edges[i].b] - vertices[edges[i].a]));
  for (size_t light = 0; light < lights_.size(); ++light) {
    if (!(lights_[light].radius > 0.0f)) continue;
    auto group = std::make_unique<Edges>(
        Edges{slot, silhouette_segments(vertices, triangles, edges, lights_[light].centre, faces_.back()->toward[light]),
              lights_[light].centre});
    const size_t count = group->segments.size();
    attach(
        group.get(), count,
        [](const RTCBoundsFunctionArguments* args) {
          const Edges& m = group_of<Edges>(args->geometryUserPtr);
          const Segment& e = m.segments[args->primID];
          const glm::vec3 grow = edge_growth(e, m.centre, grow_of(args->geometryUserPtr));
          const glm::vec3 lo = glm::min(e[0], e[1]) - grow, hi = glm::max(e[0], e[1]) + grow;
          *args->bounds_o = {lo.x, lo.y, lo.z, 0.0f, hi.x, hi.y, hi.z, 0.0f};
        },
        [](const RTCOccludedFunctionNArguments* args) {
          auto* q = reinterpret_cast<Query*>(args->context);
          const Edges& m = group_of<Edges>(args->geometryUserPtr);
          const Segment& e = m.segments[args->primID];
          SilhouetteTerms& terms = q->meshes[m.slot];
          for (unsigned i = 0; i < args->N; ++i)
            if (args->valid[i] != 0) {
              ++q->candidates;
              add_edge_term(q->p, q->l, q->bu, q->bw, std::max(q->t_begin, q->t_min), std::min(q->t_end, q->D), q->D, q->R,
                            e[0], e[1], terms);
            }
          if (terms.near) q->near_slots |= 1u << m.slot;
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
  float size = 0.0f;
  if (!sizes_.empty()) {
    std::nth_element(sizes_.begin(), sizes_.begin() + ptrdiff_t(sizes_.size() / 2), sizes_.end());
    size = sizes_[sizes_.size() / 2];
  }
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
  reaches_.assign(lights_.size(), {});
  for (size_t k = 0; k < pending_.size(); ++k) {
    const Pending& p = pending_[k];
    std::vector<Box> boxes;
    if (p.count <= kBoxedOneByOne) {
      LevelUser ungrown{p.group, 0.0f};
      for (size_t i = 0; i < p.count; ++i) {
        RTCBounds b;
        RTCBoundsFunctionArguments args{&ungrown, unsigned(i), 0, &b};
        p.bounds(&args);
        boxes.push_back({{b.lower_x, b.lower_y, b.lower_z}, {b.upper_x, b.upper_y, b.upper_z}});
      }
    } else {
      boxes.push_back(unions[k]);
    }
    for (size_t light = 0; light < lights_.size(); ++light)
      if (lights_[light].radius > 0.0f && (p.light < 0 || size_t(p.light) == light))
        for (const Box& b : boxes) reaches_[light].push_back({b, true});
  }
  if (hard_box)
    for (size_t light = 0; light < lights_.size(); ++light)
      if (lights_[light].radius > 0.0f) reaches_[light].push_back({*hard_box, false});
  // Each light's levels grow by its own radius (a smaller light beside a bigger one would
  // otherwise meet the candidates of the bigger one's penumbra), so a geometry of every light's
  // (spheres) is a geometry per light and level, over the same primitives.
  for (size_t light = 0; light < lights_.size(); ++light) {
    const float R = lights_[light].radius;
    if (!(R > 0.0f)) continue;
    const float smallest = std::clamp(sizes_.empty() ? 0.25f : 0.25f * size / R, 1.0f / 1024.0f, 1.0f);
    std::vector<float> fractions = {1.0f};
    while (fractions.back() * kLevelRatio >= smallest)
      fractions.push_back(fractions.back() * kLevelRatio);
    std::reverse(fractions.begin(), fractions.end());
    for (float fraction : fractions) {
      RTCScene scene = levels_[light].emplace_back(Level{fraction, embree::Scene(rtcNewScene(device_))}).scene.get();
      for (const Pending& p : pending_) {
        if (p.light >= 0 && size_t(p.light) != light) continue;
        level_users_.push_back(std::make_unique<LevelUser>(LevelUser{p.group, fraction * R}));
        embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER));
        rtcSetGeometryUserPrimitiveCount(g.get(), unsigned(p.count));
        rtcSetGeometryUserData(g.get(), level_users_.back().get());
        rtcSetGeometryBoundsFunction(g.get(), p.bounds, nullptr);
        rtcSetGeometryIntersectFunction(g.get(), ignore_intersect);  // only occlusion queries come here
        rtcSetGeometryOccludedFunction(g.get(), p.occluded);
        rtcCommitGeometry(g.get());
        rtcAttachGeometry(scene, g.get());
      }
      // A hard occluder answers for the part of the ray it is asked about: each segment.
      for (RTCGeometry g : hard_occluders_) rtcAttachGeometry(scene, g);
      rtcCommitScene(scene);
    }
  }
  for (const embree::Scene& scene : mesh_scenes_) rtcCommitScene(scene.get());
  pending_.clear();
  sizes_ = {};
}

float PenumbraScene::visibility(glm::vec3 p, glm::vec3 l, float D, size_t light, const SceneState& state,
                                unsigned* candidates) const {
  Query q;
  // Whichever return ends the query, it reports what it met.
  struct Report {
    const Query& q;
    unsigned* out;
    ~Report() {
      if (out != nullptr) *out = q.candidates;
    }
  } report{q, candidates};
  q.context.state = &state;
  q.p = p;
  q.l = l;
  const Basis basis = orthonormal_basis(l);
  q.bu = basis.u;
  q.bw = basis.w;
  q.D = D;
  q.R = lights_[light].radius;
  q.light = light;
  q.t_min = epsilon_;
  q.visible = 1.0f;
  // Each segment against the level grown for it. A sphere's term is computed over the whole ray,
  // so one found in two segments counts once (the minimum); an edge's over the segment's depths
  // only, so the parts of an edge found in two segments add up to the edge.
  const glm::vec3 inverse = 1.0f / l;
  // The boxes the whole ray meets grown the most: only those can meet one of its segments.
  const std::vector<Reach>& reaches = reaches_[light];
  std::array<const Reach*, kNearBoxes> near;
  size_t near_count = 0;
  bool every_box = false;
  for (const Reach& reach : reaches) {
    const float g = reach.grows ? q.R : 0.0f;
    if (!segment_meets(p, inverse, 0.0f, D, reach.box.lower - g, reach.box.upper + g)) continue;
    if (near_count == kNearBoxes) {
      every_box = true;
      break;
    }
    near[near_count++] = &reach;
  }
  auto segment_meets_a_box = [&](float t_begin, float t_end, float fraction) {
    const auto meets = [&](const Reach& reach) {
      const float g = reach.grows ? fraction * q.R : 0.0f;
      return segment_meets(p, inverse, t_begin, t_end, reach.box.lower - g, reach.box.upper + g);
    };
    if (every_box) return std::any_of(reaches.begin(), reaches.end(), meets);
    return std::any_of(near.begin(), near.begin() + ptrdiff_t(near_count), [&](const Reach* r) { return meets(*r); });
  };
  float t_begin = 0.0f;
  for (const Level& level : levels_[light]) {
    if (near_count == 0 && !every_box) break;
    const float t_end = level.fraction * D;
    if (segment_meets_a_box(t_begin, t_end, level.fraction)) {
      q.t_begin = t_begin;
      q.t_end = t_end;
      RTCRay r = embree::single_ray(p, l, t_begin, t_end);
      rtcOccluded1(level.scene.get(), &q.context.rtc, &r);
      if (r.tfar < 0.0f || q.visible <= 0.0f) return 0.0f;
    }
    t_begin = t_end;
  }
  for (size_t slot = 0; slot < mesh_scenes_.size(); ++slot) {
    const Box& box = mesh_boxes_[slot];
    if (!segment_meets(p, inverse, q.t_min, D, box.lower, box.upper)) continue;
    // Where an edge crosses the light, the layers the ray to the centre passes; elsewhere only
    // whether it passes one (the first face met ends the traversal): blocked with no silhouette
    // edge across the light is an umbra, whatever the other meshes.
    SilhouetteTerms& terms = q.meshes[slot];
    q.counting = terms.near;
    RTCRay r = embree::single_ray(p, l, q.t_min, D);
    rtcOccluded1(mesh_scenes_[slot].get(), &q.context.rtc, &r);
    q.counting = false;
    if (r.tfar < 0.0f) return 0.0f;
  }
  // Only a slot with an edge across the light can hide part of it now (one that blocks the
  // centre with none returned 0 above).
  float visible = q.visible;
  for (uint32_t slots = q.near_slots; slots != 0; slots &= slots - 1)
    visible = std::min(visible, q.meshes[size_t(std::countr_zero(slots))].visibility());
  return visible;
}

}  // namespace frameless
