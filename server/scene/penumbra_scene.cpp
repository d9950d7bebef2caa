#include "scene/penumbra_scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <numbers>
#include <unordered_map>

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
  float depth[3];
  for (int i = 0; i < 3; ++i) depth[i] = glm::dot(v[size_t(i)] - p, l);
  float lo = std::min({depth[0], depth[1], depth[2]}), hi = std::max({depth[0], depth[1], depth[2]});
  if (hi <= t_min || lo >= D) return 1.0f;
  // Where the ray meets the triangle's plane, kept within the triangle's depth range.
  glm::vec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
  float denom = glm::dot(n, l);
  float t = std::abs(denom) > 1e-12f * glm::length(n) ? glm::dot(v[0] - p, n) / denom : (lo + hi) / 2;
  t = std::clamp(t, lo, hi);
  if (t <= t_min || t >= D) return 1.0f;  // the point's own surface, or past the light

  // The triangle seen along the ray: 2D coordinates around the ray, which is the origin.
  const auto [bu, bw] = orthonormal_basis(l);
  glm::vec2 q[3];
  for (int i = 0; i < 3; ++i) q[i] = {glm::dot(v[size_t(i)] - p, bu), glm::dot(v[size_t(i)] - p, bw)};
  float area = cross2(q[1].x - q[0].x, q[1].y - q[0].y, q[2].x - q[0].x, q[2].y - q[0].y);
  if (area == 0.0f) return 1.0f;  // edge-on: its neighbours cover it
  const float orient = area > 0.0f ? 1.0f : -1.0f;

  float inside_min = HUGE_VALF;  // nearest silhouette edge line, when the ray is inside
  float outside_min = HUGE_VALF;  // nearest silhouette edge, when outside
  bool outside = false, any_silhouette = false;
  for (int k = 0; k < 3; ++k) {
    glm::vec2 a = q[k], b = q[(k + 1) % 3];
    glm::vec2 e = b - a;
    float len = glm::length(e);
    if (len == 0.0f) continue;
    float inward = orient * cross2(e.x, e.y, -a.x, -a.y) / len;  // signed distance of the ray, > 0 inside
    if (!silhouette[size_t(k)]) {
      if (inward < 0.0f) return 1.0f;  // across a shared edge: the neighbour's business
      continue;
    }
    any_silhouette = true;
    inside_min = std::min(inside_min, inward);
    if (inward < 0.0f) outside = true;
    outside_min = std::min(outside_min, segment_distance(a, b));
  }
  if (!any_silhouette) return 0.0f;  // deep inside the mesh's shadow
  float delta = R * t / D;
  return penumbra_visibility(outside ? outside_min : -inside_min, delta);
}

struct PenumbraScene::Spheres {
  std::vector<glm::vec4> spheres;
  float grow;
};

struct PenumbraScene::Triangles {
  std::vector<glm::vec3> vertices;
  std::vector<glm::uvec3> triangles;
  std::vector<glm::vec3> normals;                    // per face, unnormalized
  std::vector<std::array<int32_t, 3>> neighbours;    // per edge v0v1, v1v2, v2v0; -1: boundary
  float grow;
};

namespace {

struct Query {
  TraceContext context;  // first, so Embree's pointer is the query's (and hard occluders read it)
  glm::vec3 p, l;
  float D, R, t_min;
  float visible;
};

template <typename Group>
const Group& group_of(const void* user) {
  return *static_cast<const Group*>(user);
}

void stop(const RTCOccludedFunctionNArguments* args, unsigned i) { RTCRayN_tfar(args->ray, args->N, i) = -HUGE_VALF; }

void ignore_intersect(const RTCIntersectFunctionNArguments*) {}

}  // namespace

PenumbraScene::PenumbraScene(RTCDevice device, float max_light_radius, float ray_epsilon)
    : device_(device), grow_(max_light_radius), epsilon_(ray_epsilon), scene_(rtcNewScene(device)) {}

PenumbraScene::~PenumbraScene() = default;

void PenumbraScene::add_spheres(std::vector<glm::vec4> spheres) {
  const size_t count = spheres.size();
  auto group = std::make_unique<Spheres>(Spheres{std::move(spheres), grow_});
  attach(
      group.get(), count,
      [](const RTCBoundsFunctionArguments* args) {
        const Spheres& s = group_of<Spheres>(args->geometryUserPtr);
        glm::vec4 c = s.spheres[args->primID];
        float r = c.w + s.grow;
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
  group->vertices = std::move(vertex_list);
  group->triangles = std::move(triangle_list);
  const std::vector<glm::vec3>& vertices = group->vertices;
  const std::vector<glm::uvec3>& triangles = group->triangles;
  group->grow = grow_;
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
        glm::vec3 lo = glm::min(m.vertices[t.x], glm::min(m.vertices[t.y], m.vertices[t.z])) - m.grow;
        glm::vec3 hi = glm::max(m.vertices[t.x], glm::max(m.vertices[t.y], m.vertices[t.z])) + m.grow;
        *args->bounds_o = {lo.x, lo.y, lo.z, 0.0f, hi.x, hi.y, hi.z, 0.0f};
      },
      [](const RTCOccludedFunctionNArguments* args) {
        auto* q = reinterpret_cast<Query*>(args->context);
        const Triangles& m = group_of<Triangles>(args->geometryUserPtr);
        const uint32_t f = args->primID;
        const glm::uvec3& t = m.triangles[f];
        // An edge is on the silhouette when the faces beside it face opposite ways along the ray.
        const bool facing = glm::dot(m.normals[f], q->l) > 0.0f;
        std::array<bool, 3> silhouette;
        for (int k = 0; k < 3; ++k) {
          int32_t other = m.neighbours[f][size_t(k)];
          silhouette[size_t(k)] = other < 0 || (glm::dot(m.normals[size_t(other)], q->l) > 0.0f) != facing;
        }
        for (unsigned i = 0; i < args->N; ++i) {
          if (args->valid[i] == 0) continue;
          float v = triangle_penumbra(q->p, q->l, q->t_min, q->D, q->R, {m.vertices[t.x], m.vertices[t.y], m.vertices[t.z]},
                                      silhouette);
          q->visible = std::min(q->visible, v);
          if (q->visible <= 0.0f) stop(args, i);
        }
      });
  triangles_.push_back(std::move(group));
}

void PenumbraScene::attach(void* user, size_t count, RTCBoundsFunction bounds, RTCOccludedFunctionN occluded) {
  embree::Geometry g(rtcNewGeometry(device_, RTC_GEOMETRY_TYPE_USER));
  rtcSetGeometryUserPrimitiveCount(g.get(), unsigned(count));
  rtcSetGeometryUserData(g.get(), user);
  rtcSetGeometryBoundsFunction(g.get(), bounds, nullptr);
  rtcSetGeometryIntersectFunction(g.get(), ignore_intersect);  // only occlusion queries come here
  rtcSetGeometryOccludedFunction(g.get(), occluded);
  rtcCommitGeometry(g.get());
  rtcAttachGeometry(scene_.get(), g.get());
}

void PenumbraScene::add_hard_occluder(RTCGeometry geometry) { rtcAttachGeometry(scene_.get(), geometry); }

void PenumbraScene::commit() { rtcCommitScene(scene_.get()); }

float PenumbraScene::visibility(glm::vec3 p, glm::vec3 l, float D, float R, const SceneState& state) const {
  Query q;
  q.context.state = &state;
  q.p = p;
  q.l = l;
  q.D = D;
  q.R = R;
  q.t_min = epsilon_;
  q.visible = 1.0f;
  RTCRay r;
  r.org_x = p.x, r.org_y = p.y, r.org_z = p.z;
  r.dir_x = l.x, r.dir_y = l.y, r.dir_z = l.z;
  r.tnear = 0.0f;
  r.tfar = D;
  r.time = 0.0f;
  r.mask = ~0u;
  r.id = 0;
  r.flags = 0;
  rtcOccluded1(scene_.get(), &q.context.rtc, &r);
  return r.tfar < 0.0f ? 0.0f : q.visible;
}

}  // namespace frameless
