#pragma once
// A triangle mesh as one occluder of a spherical light (the approximate soft shadows of
// penumbra_scene.h). Seen from a receiver p, the light is a disc of radius R around its centre c,
// across the shadow ray; the mesh covers the part of it inside the mesh's outline projected from
// p onto the disc's plane. That area is an integral around the outline (Green's theorem), so it is
// a sum over the outline's edges, and only the edges whose projection crosses the disc add to it
// beyond what the centre's own ray says (the idea of soft shadow volumes, Assarsson and
// Akenine-Moller 2003):
//
//   covered = the layers the ray to c passes + sum over edges crossing the disc of their term,
//   an edge's term = (the signed area of the triangle c P Q - that of the sector c P Q) / (pi R^2),
//
// P, Q the ends of the edge's projection inside the disc, the edge directed with the mesh on its
// left. A straight edge gives the paper's disc_visible_fraction; a bend, a corner, a notch or a
// second part of the mesh beside the first each adds what it covers, which the paper's nearest
// edge cannot tell. Where parts overlap, the sum counts the overlap once per part: SilhouetteTerms
// takes that excess off, estimated at fixed points of the disc.
//
// The outline is taken as the light's centre sees it, once per light when the scene is built
// (every shadow ray of a light ends at its centre, so a face turns toward the centre or away
// whatever the receiver): the mesh's edges between faces on different sides of the centre (plane
// tests) and its border. A knot of 96k triangles has a few thousand; an edge two faces share that
// face the same way is inside the shadow, so no light leaks along it, however fine the mesh.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <numbers>
#include <vector>

namespace frameless {

// Points spread evenly over the unit disc (a Fibonacci spiral): where parts of a mesh overlap as
// seen from the receiver, the edge terms count the overlap once per part, and these points tell
// how much of the disc is covered twice or more.
constexpr int kDiscSamples = 32;
struct DiscSamples {
  std::array<float, kDiscSamples> x, y;
};
DiscSamples make_disc_samples();
inline const DiscSamples kDiscSamplePoints = make_disc_samples();

// One mesh's terms for one shadow ray.
//
// The edge terms add up to the integral over the disc of the mesh's layer count k (how many
// times the ray toward that point of the light passes through the mesh): the count on the ray to
// the centre (`layers`) plus each edge's term. The light a point gets is the part of the disc
// where k is 0, so where parts overlap (k >= 2) the integral counts too much: the integral of
// min(k, 1) is that of k less that of max(k - 1, 0) (and where silhouettes seen from the centre
// and from the receiver disagree, plus that of max(-k, 0)), and these last two are estimated at
// the disc samples, whose counts are the centre's plus the edges crossed on the way out to them.
struct SilhouetteTerms {
  int front = 0, back = 0;  // faces the ray to the centre passes turned toward the centre, away
  bool near = false;        // an edge's projection crosses the light's disc
  float covered = 0.0f;     // the edges' terms so far, in units of the disc's area
  // Per sample, once `near`: the edges crossed on the way out from the centre, signed.
  std::array<float, kDiscSamples> crossed;
  // A closed surface is passed through once per layer, a face toward the centre and one away; a
  // sheet (a border) once: so many layers as the more of the two.
  int layers() const { return std::max(front, back); }
  // The visible fraction of the light.
  float visibility() const {
    const float centre = float(layers());
    float excess = 0.0f;
    if (near)
      for (size_t j = 0; j < size_t(kDiscSamples); ++j) {
        const float k = centre + crossed[j];
        excess += std::max(k - 1.0f, 0.0f) - std::max(-k, 0.0f);
      }
    const float coverage = centre + covered - excess / float(kDiscSamples);
    return 1.0f - std::clamp(coverage, 0.0f, 1.0f);
  }
};

// Each edge of a mesh once (vertices welded by position, so meshes whose vertices are repeated
// per face still know their neighbours), with the faces beside it: `right` -1 for an edge of the
// border, or one of three or more faces (treated as a border: always on the silhouette).
struct MeshEdge {
  uint32_t a, b;        // vertex indices
  int32_t left, right;  // faces
};
std::vector<MeshEdge> mesh_edges(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles);

// The silhouette seen from `centre`: its edges as segments, each directed so that the mesh lies
// on the positive side of the plane through it and the centre (its normal (a - c) x (b - c));
// both faces of a silhouette edge lie on that side. A face turns toward the centre when the centre
// lies strictly in front of its plane (counter-clockwise winding).
using Segment = std::array<glm::vec3, 2>;
std::vector<Segment> silhouette_segments(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                                         const std::vector<MeshEdge>& edges, glm::vec3 centre,
                                         const std::vector<bool>& toward);
// Per face: turned toward `centre` (the silhouette's test, and the layer counts' front faces).
std::vector<bool> faces_toward(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                               glm::vec3 centre);

// How far a segment level's box around the silhouette edge e grows along each axis, for the
// level's growth g (the most delta can be in its segment of the ray). A shadow ray passing within
// delta of a point x of the edge meets the box at the ray's point at x's depth, which lies within
// delta of x across the ray; the ray runs toward the light's centre, so within the angle
// asin(delta / |centre - x|) of x's own direction to the centre, and across it an axis i takes at
// most delta sqrt(1 - l_i^2). Along the edge that direction turns by at most asin(|e| / L) (L the
// centre's distance from the edge): so each axis grows by g (sqrt(1 - w_i^2) + (|e| + g) / L) at
// most g, w the direction from either end to the centre. A light overhead grows the boxes of the
// edges below it little upward, where they were grown by g as much as across.
inline glm::vec3 edge_growth(const std::array<glm::vec3, 2>& e, glm::vec3 centre, float g) {
  if (!(g > 0.0f)) return glm::vec3(0.0f);
  const glm::vec3 d = e[1] - e[0];
  const float dd = glm::dot(d, d);
  const float u = dd > 0.0f ? std::clamp(glm::dot(centre - e[0], d) / dd, 0.0f, 1.0f) : 0.0f;
  const float L = glm::length(centre - (e[0] + u * d));
  if (!(L > 0.0f)) return glm::vec3(g);
  const float turn = (std::sqrt(dd) + g) / L;
  glm::vec3 across(0.0f);
  for (const glm::vec3& x : e) {
    const glm::vec3 w = glm::normalize(centre - x);
    across = glm::max(across, glm::sqrt(glm::max(glm::vec3(0.0f), 1.0f - w * w)));
  }
  return g * glm::min(glm::vec3(1.0f), across + turn);
}

// Adds the directed edge A -> B (the mesh on its left) against the unit disc at the origin, both
// in the disc's units: for its part P -> Q inside the disc, its term ((the signed area of the
// triangle O P Q - that of the sector O P Q) / pi) and, per disc sample the part separates from
// the centre, +1 when the way out to the sample enters the mesh there, -1 when it leaves.
inline void add_disc_edge(glm::vec2 a, glm::vec2 b, SilhouetteTerms& terms) {
  const glm::vec2 e = b - a;
  const float ee = glm::dot(e, e), ae = glm::dot(a, e);
  if (!(ee > 0.0f)) return;
  const float discriminant = ae * ae - ee * (glm::dot(a, a) - 1.0f);
  if (!(discriminant > 0.0f)) return;
  const float root = std::sqrt(discriminant);
  const float s0 = std::max((-ae - root) / ee, 0.0f), s1 = std::min((-ae + root) / ee, 1.0f);
  if (!(s0 < s1)) return;
  const glm::vec2 p = a + s0 * e, q = a + s1 * e;
  const float cross = p.x * q.y - p.y * q.x;
  terms.covered += (cross - std::atan2(cross, glm::dot(p, q))) / (2.0f * std::numbers::pi_v<float>);
  // The centre is on the mesh's side (left of P -> Q) when O P Q turns counter-clockwise; the
  // samples' counts start once an edge crosses the disc (a query's slots stay untouched else).
  const bool centre_left = cross > 0.0f;
  const float step = centre_left ? -1.0f : 1.0f;
  if (!terms.near) terms.crossed.fill(0.0f);
  terms.near = true;
  const glm::vec2 d = q - p;
  const DiscSamples& samples = kDiscSamplePoints;
  // Branch-free, so that it runs four or more samples at a time.
  for (size_t j = 0; j < size_t(kDiscSamples); ++j) {
    const float sx = samples.x[j], sy = samples.y[j];
    // The sample on the other side of the line P Q from the centre, and P, Q on either side of
    // the way out to it.
    const float side = d.x * (sy - p.y) - d.y * (sx - p.x);
    const float at_p = sx * p.y - sy * p.x, at_q = sx * q.y - sy * q.x;
    const bool crosses = ((side > 0.0f) != centre_left) & ((at_p > 0.0f) != (at_q > 0.0f));
    terms.crossed[j] += crosses ? step : 0.0f;
  }
}

// Adds the directed silhouette edge a -> b's term for the shadow ray p + t l toward a light of
// radius R at distance D, (bu, bw) an orthonormal basis across l: the part of the edge at depths
// t in [t0, t1] (within (t_min, D)), projected from p onto the light's plane. The scene's levels
// each ask for their own depths, so an edge met by two of them counts once in all. Inline: the
// scene's edge callbacks run it for every edge near every shadow ray.
inline void add_edge_term(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t0, float t1, float D, float R,
                          glm::vec3 a, glm::vec3 b, SilhouetteTerms& terms) {
  const glm::vec3 pa = a - p, pb = b - p;
  const float depth_a = glm::dot(pa, l), depth_b = glm::dot(pb, l);
  if (std::max(depth_a, depth_b) <= t0 || std::min(depth_a, depth_b) >= t1) return;  // no point of it between
  // Across the ray (the ray at the origin): linear along the edge, as the depth is.
  const glm::vec2 a2(glm::dot(pa, bu), glm::dot(pa, bw)), b2(glm::dot(pb, bu), glm::dot(pb, bw));
  const glm::vec2 e = b2 - a2;
  // Most edges a ray's levels meet pass outside the cone from p to the light's disc: the edge's
  // least distance from the ray against the cone's widest radius over its depths tells them,
  // before the clipping and the projection's divisions.
  {
    const float widest = R * std::min(std::max(depth_a, depth_b), t1) / D, widest2 = widest * widest;
    const float ae = glm::dot(a2, e), be = glm::dot(b2, e);
    if (ae >= 0.0f) {  // a is the nearest point
      if (glm::dot(a2, a2) >= widest2) return;
    } else if (be <= 0.0f) {  // b is
      if (glm::dot(b2, b2) >= widest2) return;
    } else {  // a point between: its squared distance is (a x e)^2 / e.e
      const float c = a2.x * e.y - a2.y * e.x;
      if (c * c >= widest2 * glm::dot(e, e)) return;
    }
  }
  // The edge's part between the depths t0 and t1.
  float s0 = 0.0f, s1 = 1.0f;
  const float change = depth_b - depth_a;
  if (change != 0.0f) {
    const float at0 = (t0 - depth_a) / change, at1 = (t1 - depth_a) / change;
    s0 = std::max(s0, std::min(at0, at1));
    s1 = std::min(s1, std::max(at0, at1));
    if (!(s0 < s1)) return;
  }
  // Projected onto the light's plane, in units of R.
  const float depth_from = depth_a + s0 * change, depth_to = depth_a + s1 * change;
  const glm::vec2 A = (D / (R * depth_from)) * (a2 + s0 * e), B = (D / (R * depth_to)) * (a2 + s1 * e);
  // The mesh lies on the negative side of the plane through p and the edge (normal pa x pb) as
  // seen from p, since it lies on the positive side of the plane through the centre and the edge
  // as seen from the centre: on the light's plane, against this normal's part across l.
  const glm::vec3 n = glm::cross(pa, pb);
  const glm::vec2 outward(glm::dot(n, bu), glm::dot(n, bw));
  const glm::vec2 d = B - A;
  if (d.y * outward.x - d.x * outward.y > 0.0f)
    add_disc_edge(A, B, terms);
  else
    add_disc_edge(B, A, terms);
}

// The reference the scene's edge BVHs are tested against: one triangle's terms, given which of
// its edges (v0v1, v1v2, v2v0) to add (its silhouette edges, each edge of the mesh by one of its
// faces only): those edges' terms, directed by the triangle's third vertex as the light's centre
// (p + D l) sees it, and a front or back layer when the ray passes through it between t_min and D.
void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& edges, SilhouetteTerms& terms);
// One triangle alone: its visible fraction given which of its edges are on the silhouette.
float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette);

}  // namespace frameless
