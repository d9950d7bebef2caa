#pragma once
// A triangle mesh as one occluder of a spherical light (the approximate soft shadows of
// penumbra_scene.h): its silhouette is made of its edges between a face turned toward the light
// and one turned away, and of its border. A shadow ray the mesh blocks sees the light as far as
// the nearest silhouette edge within delta lets it (the inner penumbra), one it misses as far as
// the nearest such edge takes it away (the outer); an edge two faces share that face the same way
// is inside the shadow, so no light leaks along it, however fine the mesh.
//
// Every shadow ray of a light ends at the light's centre, so each face turns toward that centre
// or away from it whatever the receiver: the silhouette is the mesh's edges between faces on
// different sides of the centre (plane tests), found once per light when the scene is built.
// A shadow ray then meets only those edges (a knot of 96k triangles has a few thousand), where
// testing every triangle near it met thousands of candidates per ray.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <vector>

namespace frameless {

// One mesh's terms for one shadow ray: whether the mesh blocks the light's centre, and its
// nearest silhouette edge in units of delta at that edge's depth.
//
// A ray the mesh blocks gets light only past an edge of the mesh's outline: where the surface
// folds (a bump, a tube in front of another), the fold's silhouette edge lies inside the
// outline, with more of the mesh beyond it, and let light into the umbra. So the edges within
// delta of a blocked ray are kept as candidates (the kCandidates nearest), and the nearest one a
// ray passing just beyond it gets by (escape_ray) is the one that counts.
struct SilhouetteTerms {
  struct Candidate {
    float ratio;        // distance / delta
    glm::vec3 beyond;   // a point just past the edge's nearest point, away from the ray
  };
  // Near a dense mesh's outline dozens of silhouette edges lie within delta of a ray, most of
  // them folds (50 to 135 where the bunny meets its floor): the outline may be the tenth nearest.
  static constexpr int kCandidates = 16;
  bool blocked = false;
  float nearest = HUGE_VALF;
  std::array<Candidate, kCandidates> candidates;
  int candidate_count = 0;
  int farthest = 0;  // once full: the candidate the next nearer one replaces
  void add(float ratio, glm::vec3 beyond);
  // The candidates, nearest first.
  void sort_candidates();
  float visibility() const;  // disc_visible_fraction(-nearest) when blocked, (+nearest) when not
};
// How far past an edge's nearest point the escape ray passes, in units of delta.
constexpr float kEscapeMargin = 0.01f;

// Each edge of a mesh once (vertices welded by position, so meshes whose vertices are repeated
// per face still know their neighbours), with the faces beside it: `right` -1 for an edge of the
// border, or one of three or more faces (treated as a border: always on the silhouette).
struct MeshEdge {
  uint32_t a, b;        // vertex indices
  int32_t left, right;  // faces
};
std::vector<MeshEdge> mesh_edges(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles);

// The silhouette seen from `centre`: its edges as segments. A face turns toward the centre when
// the centre lies strictly in front of its plane (counter-clockwise winding).
using Segment = std::array<glm::vec3, 2>;
std::vector<Segment> silhouette_segments(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                                         const std::vector<MeshEdge>& edges, glm::vec3 centre);

// Drops the silhouette edges the mesh itself hides from `centre` (points at kHiddenSamples along
// the edge, each hidden: hides(centre, point) says the mesh lies between them). They are folds
// behind the mesh's nearer parts as the light sees it (more than half the bunny's silhouette):
// a ray passing one passes the part hiding it too, so they only filled the candidates with
// edges whose escape rays fail and cost every shadow ray near them a callback.
constexpr std::array<float, 3> kHiddenSamples = {0.1f, 0.5f, 0.9f};
// How far toward a sample the ray that asks whether the mesh hides it goes, of the way (short of
// the edge's own faces).
constexpr float kHiddenRayLength = 0.999f;
template <typename Hides>
void drop_hidden_segments(std::vector<Segment>& segments, glm::vec3 centre, Hides&& hides) {
  std::erase_if(segments, [&](const Segment& e) {
    return std::all_of(kHiddenSamples.begin(), kHiddenSamples.end(),
                       [&](float u) { return hides(centre, e[0] + u * (e[1] - e[0])); });
  });
}

// Adds the edge a-b seen along the ray (2D, the ray at the origin), its ends at depths depth_a and
// depth_b, to the terms of the shadow ray p + t l, t in (t_min, D), toward a light of radius R:
// the edge's point nearest the ray, its depth t there and delta = R t / D: nearest = distance / delta.
// Within delta, the edge is a candidate; `beyond` is then its 3D nearest point (as a + u (b - a))
// moved past it, away from the ray: given the ray's frame p, l, bu, bw.
inline void add_projected_edge(glm::vec2 a, glm::vec2 b, float depth_a, float depth_b, float t_min, float D, float R,
                               glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, SilhouetteTerms& terms) {
  const glm::vec2 e = b - a;
  const float len2 = glm::dot(e, e);
  if (len2 == 0.0f) return;
  const float u = std::clamp(-glm::dot(a, e) / len2, 0.0f, 1.0f);
  const float t = depth_a + u * (depth_b - depth_a);
  if (t <= t_min || t >= D) return;  // behind the point, or past the light
  const float delta = R * t / D;
  const glm::vec2 offset = a + u * e;
  // Most edges a ray meets are neither within delta nor nearer than one met before: those are
  // told from the squared distance, before the square root and the division.
  const float distance2 = glm::dot(offset, offset), bound = std::max(1.0f, terms.nearest) * delta;
  if (distance2 >= bound * bound && delta > 0.0f) return;
  const float distance = std::sqrt(distance2);
  const float ratio = delta > 0.0f ? distance / delta : (distance > 0.0f ? HUGE_VALF : 0.0f);
  terms.nearest = std::min(terms.nearest, ratio);
  if (ratio < 1.0f) {
    const glm::vec2 out = distance > 0.0f ? offset / distance : glm::vec2(1.0f, 0.0f);
    const glm::vec2 past = offset + out * (kEscapeMargin * delta);
    terms.add(ratio, p + t * l + past.x * bu + past.y * bw);
  }
}

// The same for the edge a-b in space; (bu, bw) an orthonormal basis across l. Inline: the scene's
// edge callbacks run it for every edge near every shadow ray.
inline void add_edge_term(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                          glm::vec3 a, glm::vec3 b, SilhouetteTerms& terms) {
  const glm::vec3 pa = a - p, pb = b - p;
  const float depth_a = glm::dot(pa, l), depth_b = glm::dot(pb, l);
  if (std::max(depth_a, depth_b) <= t_min || std::min(depth_a, depth_b) >= D) return;  // no point of it between
  add_projected_edge({glm::dot(pa, bu), glm::dot(pa, bw)}, {glm::dot(pb, bu), glm::dot(pb, bw)}, depth_a, depth_b,
                     t_min, D, R, p, l, bu, bw, terms);
}

// The ray that tells whether a blocked ray's candidate lies on the outline: from p through the
// candidate's `beyond` point, as far as the light (distance D along l).
struct EscapeRay {
  glm::vec3 direction;
  float length;
};
inline EscapeRay escape_ray(glm::vec3 p, glm::vec3 l, float D, glm::vec3 beyond) {
  const glm::vec3 d = beyond - p;
  const float along = glm::dot(d, l);
  const glm::vec3 direction = glm::normalize(d);
  return {direction, along > 0.0f ? D / glm::dot(direction, l) : 0.0f};
}

// The reference the scene's edge BVHs are tested against: one triangle's terms, given which of
// its edges (v0v1, v1v2, v2v0) are on the silhouette: its silhouette edges' terms, and blocked
// when the ray passes through it between t_min and D.
void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& silhouette, SilhouetteTerms& terms);
float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette);

}  // namespace frameless
