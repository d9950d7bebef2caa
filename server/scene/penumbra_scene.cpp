#include "scene/penumbra_scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <numbers>
#include <unordered_map>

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

namespace {

float cross2(float ax, float ay, float bx, float by) { return ax * by - ay * bx; }

// Distance from the origin to segment a-b in the plane.
float segment_distance(glm::vec2 a, glm::vec2 b) {
  glm::vec2 e = b - a;
  float len2 = glm::dot(e, e);
  float s = len2 > 0.0f ? std::clamp(-glm::dot(a, e) / len2, 0.0f, 1.0f) : 0.0f;
  return glm::length(a + s * e);
}

}  // namespace

float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette) {
  const auto [bu, bw] = orthonormal_basis(l);
  SilhouetteTerms terms;
  add_triangle_terms(p, l, bu, bw, t_min, D, R, v, silhouette, terms);
  return terms.visibility();
}

float SilhouetteTerms::visibility() const {
  if (blocked) return nearest < 1.0f ? disc_visible_fraction(-nearest) : 0.0f;
  return nearest < 1.0f ? disc_visible_fraction(nearest) : 1.0f;
}

void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& silhouette, SilhouetteTerms& terms) {
  float depth[3];
  for (int i = 0; i < 3; ++i) depth[i] = glm::dot(v[size_t(i)] - p, l);
  const float lo = std::min({depth[0], depth[1], depth[2]}), hi = std::max({depth[0], depth[1], depth[2]});
  if (hi <= t_min || lo >= D) return;
  // The triangle seen along the ray: 2D coordinates around the ray, which is the origin.
  glm::vec2 q[3];
  for (int i = 0; i < 3; ++i) q[i] = {glm::dot(v[size_t(i)] - p, bu), glm::dot(v[size_t(i)] - p, bw)};
  const float area = cross2(q[1].x - q[0].x, q[1].y - q[0].y, q[2].x - q[0].x, q[2].y - q[0].y);
  if (area == 0.0f) return;  // edge-on: its neighbours cover it
  const float orient = area > 0.0f ? 1.0f : -1.0f;
  bool inside = true;
  for (int k = 0; k < 3; ++k) {
    const glm::vec2 a = q[k], b = q[(k + 1) % 3], e = b - a;
    const float len = glm::length(e);
    if (len == 0.0f) continue;
    if (orient * cross2(e.x, e.y, -a.x, -a.y) < 0.0f) inside = false;
    if (!silhouette[size_t(k)]) continue;
    // The edge's point nearest the ray, its depth there, and delta at that depth.
    const float u = std::clamp(-glm::dot(a, e) / (len * len), 0.0f, 1.0f);
    const float t = depth[k] + u * (depth[(k + 1) % 3] - depth[k]);
    if (t <= t_min || t >= D) continue;  // behind the point, or past the light
    const float delta = R * t / D;
    const float distance = glm::length(a + u * e);
    terms.nearest = std::min(terms.nearest, delta > 0.0f ? distance / delta : (distance > 0.0f ? HUGE_VALF : 0.0f));
  }
  if (!inside) return;
  // Where the ray meets the triangle's plane: it blocks the light's centre when that is between.
  const glm::vec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
  const float denom = glm::dot(n, l);
  float t = std::abs(denom) > 1e-12f * glm::length(n) ? glm::dot(v[0] - p, n) / denom : (lo + hi) / 2;
  t = std::clamp(t, lo, hi);
  if (t > t_min && t < D) terms.blocked = true;
}

struct PenumbraScene::Spheres {
  std::vector<glm::vec4> spheres;
};

struct PenumbraScene::Triangles {
  size_t index = 0;  // among the scene's meshes
  std::vector<glm::vec3> vertices;
  std::vector<glm::uvec3> triangles;
  std::vector<glm::vec3> normals;                    // per face, unnormalized
  std::vector<std::array<int32_t, 3>> neighbours;    // per edge v0v1, v1v2, v2v0; -1: boundary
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

constexpr float kLevelRatio = 0.70710678f;  // between the ends of consecutive segments, 1/sqrt(2)

void stop(const RTCOccludedFunctionNArguments* args, unsigned i) { RTCRayN_tfar(args->ray, args->N, i) = -HUGE_VALF; }

void ignore_intersect(const RTCIntersectFunctionNArguments*) {}

}  // namespace

PenumbraScene::PenumbraScene(RTCDevice device, float max_light_radius, float ray_epsilon)
    : device_(device), grow_(max_light_radius), epsilon_(ray_epsilon) {}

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
      });
  spheres_.push_back(std::move(group));
}

void PenumbraScene::add_triangles(std::vector<glm::vec3> vertex_list, std::vector<glm::uvec3> triangle_list) {
  auto group = std::make_unique<Triangles>();
  group->index = triangles_.size();
  group->vertices = std::move(vertex_list);
  group->triangles = std::move(triangle_list);
  const std::vector<glm::vec3>& vertices = group->vertices;
  const std::vector<glm::uvec3>& triangles = group->triangles;
  // Edges are matched by vertex position, so meshes whose vertices are duplicated per face
  // still know their neighbours.
  struct PositionHash {
    size_t operator()(const glm::vec3& v) const {
      uint32_t b[3];
      std::memcpy(b, &v, sizeof b);
      return size_t(b[0]) * 73856093u ^ size_t(b[1]) * 19349663u ^ size_t(b[2]) * 83492791u;
    }
  };
  std::unordered_map<glm::vec3, uint32_t, PositionHash> canonical;
  std::vector<uint32_t> weld(vertices.size());
  for (size_t i = 0; i < vertices.size(); ++i) weld[i] = canonical.emplace(vertices[i], uint32_t(i)).first->second;
  std::unordered_map<uint64_t, std::vector<uint32_t>> faces_of_edge;
  auto key = [&](uint32_t a, uint32_t b) {
    a = weld[a], b = weld[b];
    return a < b ? uint64_t(a) << 32 | b : uint64_t(b) << 32 | a;
  };
  group->normals.resize(triangles.size());
  group->neighbours.assign(triangles.size(), {-1, -1, -1});
  for (size_t f = 0; f < triangles.size(); ++f) {
    const glm::uvec3& t = triangles[f];
    group->normals[f] = glm::cross(vertices[t.y] - vertices[t.x], vertices[t.z] - vertices[t.x]);
    for (int k = 0; k < 3; ++k) faces_of_edge[key(t[k], t[(k + 1) % 3])].push_back(uint32_t(f));
  }
  for (size_t f = 0; f < triangles.size(); ++f) {
    const glm::uvec3& t = triangles[f];
    for (int k = 0; k < 3; ++k) {
      const auto& faces = faces_of_edge[key(t[k], t[(k + 1) % 3])];
      // Two faces: a manifold edge. One: the mesh's border. More: treated as a border.
      if (faces.size() == 2) group->neighbours[f][size_t(k)] = int32_t(faces[0] == f ? faces[1] : faces[0]);
    }
  }

  attach(
      group.get(), triangles.size(),
      [](const RTCBoundsFunctionArguments* args) {
        const Triangles& m = group_of<Triangles>(args->geometryUserPtr);
        const glm::uvec3& t = m.triangles[args->primID];
        const float grow = grow_of(args->geometryUserPtr);
        glm::vec3 lo = glm::min(m.vertices[t.x], glm::min(m.vertices[t.y], m.vertices[t.z])) - grow;
        glm::vec3 hi = glm::max(m.vertices[t.x], glm::max(m.vertices[t.y], m.vertices[t.z])) + grow;
        *args->bounds_o = {lo.x, lo.y, lo.z, 0.0f, hi.x, hi.y, hi.z, 0.0f};
      },
      [](const RTCOccludedFunctionNArguments* args) {
        auto* q = reinterpret_cast<Query*>(args->context);
        const Triangles& m = group_of<Triangles>(args->geometryUserPtr);
        const uint32_t f = args->primID;
        const glm::uvec3& t = m.triangles[f];
        // Wholly behind the point or past the light: nothing to do (before the edges' work).
        const float d0 = glm::dot(m.vertices[t.x] - q->p, q->l), d1 = glm::dot(m.vertices[t.y] - q->p, q->l),
                    d2 = glm::dot(m.vertices[t.z] - q->p, q->l);
        if (std::max({d0, d1, d2}) <= q->t_min || std::min({d0, d1, d2}) >= q->D) return;
        // An edge is on the silhouette when the faces beside it face opposite ways along the ray.
        const bool facing = glm::dot(m.normals[f], q->l) > 0.0f;
        std::array<bool, 3> silhouette;
        for (int k = 0; k < 3; ++k) {
          int32_t other = m.neighbours[f][size_t(k)];
          silhouette[size_t(k)] = other < 0 || (glm::dot(m.normals[size_t(other)], q->l) > 0.0f) != facing;
        }
        const size_t slot = std::min(m.index, Query::kMeshSlots - 1);
        q->meshes_touched = std::max(q->meshes_touched, uint32_t(slot + 1));
        for (unsigned i = 0; i < args->N; ++i) {
          if (args->valid[i] == 0) continue;
          add_triangle_terms(q->p, q->l, q->bu, q->bw, q->t_min, q->D, q->R,
                             {m.vertices[t.x], m.vertices[t.y], m.vertices[t.z]}, silhouette, q->meshes[slot]);
        }
      });
  triangles_.push_back(std::move(group));
}

void PenumbraScene::attach(const void* group, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded) {
  pending_.push_back({group, count, bounds, occluded});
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
  for (float fraction : fractions) {
    Level& level = levels_.emplace_back(Level{fraction, embree::Scene(rtcNewScene(device_))});
    for (const Pending& p : pending_) {
      level_users_.push_back(std::make_unique<LevelUser>(LevelUser{p.group, fraction * grow_}));
      embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER));
      rtcSetGeometryUserPrimitiveCount(g.get(), unsigned(p.count));
      rtcSetGeometryUserData(g.get(), level_users_.back().get());
      rtcSetGeometryBoundsFunction(g.get(), p.bounds, nullptr);
      rtcSetGeometryIntersectFunction(g.get(), ignore_intersect);  // only occlusion queries come here
      rtcSetGeometryOccludedFunction(g.get(), p.occluded);
      rtcCommitGeometry(g.get());
      rtcAttachGeometry(level.scene.get(), g.get());
    }
    // A hard occluder answers for the part of the ray it is asked about: each segment.
    for (RTCGeometry g : hard_occluders_) rtcAttachGeometry(level.scene.get(), g);
    rtcCommitScene(level.scene.get());
  }
  pending_.clear();
  sizes_ = {};
}

float PenumbraScene::visibility(glm::vec3 p, glm::vec3 l, float D, float R, const SceneState& state) const {
  Query q;
  q.context.state = &state;
  q.p = p;
  q.l = l;
  const Basis basis = orthonormal_basis(l);
  q.bu = basis.u;
  q.bw = basis.w;
  q.D = D;
  q.R = R;
  q.t_min = epsilon_;
  q.visible = 1.0f;
  // Each segment against the level grown for it; every occluder's term is computed over the
  // whole ray, so one found in two segments counts once (the minimum).
  float t_begin = 0.0f;
  for (const Level& level : levels_) {
    const float t_end = level.fraction * D;
    RTCRay r = embree::single_ray(p, l, t_begin, t_end);
    rtcOccluded1(level.scene.get(), &q.context.rtc, &r);
    if (r.tfar < 0.0f || q.visible <= 0.0f) return 0.0f;
    t_begin = t_end;
  }
  float visible = q.visible;
  for (uint32_t i = 0; i < q.meshes_touched; ++i) visible = std::min(visible, q.meshes[i].visibility());
  return visible;
}

}  // namespace frameless
