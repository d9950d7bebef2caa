#include "scene/mesh_silhouette.h"

#include <algorithm>
#include <cstring>
#include <unordered_map>

#include "scene/penumbra_scene.h"
#include "util/orthonormal_basis.h"

namespace frameless {

void SilhouetteTerms::add(float ratio, glm::vec3 beyond) {
  if (candidate_count == kCandidates && !(ratio < candidates[size_t(farthest)].ratio)) return;
  // The same point again (an edge met in two segments, edges meeting at the vertex nearest the
  // ray) is the same candidate.
  for (int i = 0; i < candidate_count; ++i)
    if (candidates[size_t(i)].ratio == ratio && candidates[size_t(i)].beyond == beyond) return;
  if (candidate_count < kCandidates) {
    candidates[size_t(candidate_count++)] = {ratio, beyond};
    if (candidate_count < kCandidates) return;
  } else {
    candidates[size_t(farthest)] = {ratio, beyond};  // the farthest gives way
  }
  farthest = int(std::max_element(candidates.begin(), candidates.end(),
                                  [](const Candidate& x, const Candidate& y) { return x.ratio < y.ratio; }) -
                 candidates.begin());
}

void SilhouetteTerms::sort_candidates() {
  std::sort(candidates.begin(), candidates.begin() + candidate_count,
            [](const Candidate& x, const Candidate& y) { return x.ratio < y.ratio; });
}

float SilhouetteTerms::visibility() const {
  if (blocked) return nearest < 1.0f ? disc_visible_fraction(-nearest) : 0.0f;
  return nearest < 1.0f ? disc_visible_fraction(nearest) : 1.0f;
}

std::vector<MeshEdge> mesh_edges(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles) {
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
  struct Faces {
    uint32_t a, b;  // the edge as the first face to name it has it
    int32_t left, right;
    int count;
  };
  std::unordered_map<uint64_t, Faces> faces_of_edge;
  faces_of_edge.reserve(triangles.size() * 3 / 2 + 1);
  std::vector<uint64_t> order;  // edges in the order they are first met, for a deterministic list
  order.reserve(triangles.size() * 3 / 2 + 1);
  for (size_t f = 0; f < triangles.size(); ++f) {
    const glm::uvec3& t = triangles[f];
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = weld[t[k]], b = weld[t[(k + 1) % 3]];
      if (a == b) continue;  // a degenerate face's collapsed edge
      const uint64_t key = a < b ? uint64_t(a) << 32 | b : uint64_t(b) << 32 | a;
      auto [it, inserted] = faces_of_edge.try_emplace(key, Faces{a, b, int32_t(f), -1, 0});
      if (inserted) order.push_back(key);
      if (++it->second.count == 2) it->second.right = int32_t(f);
    }
  }
  std::vector<MeshEdge> edges;
  edges.reserve(order.size());
  for (uint64_t key : order) {
    const Faces& e = faces_of_edge[key];
    edges.push_back({e.a, e.b, e.left, e.count == 2 ? e.right : -1});
  }
  return edges;
}

std::vector<Segment> silhouette_segments(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                                         const std::vector<MeshEdge>& edges, glm::vec3 centre) {
  auto facing = [&](int32_t f) {
    const glm::uvec3& t = triangles[size_t(f)];
    const glm::vec3 n = glm::cross(vertices[t.y] - vertices[t.x], vertices[t.z] - vertices[t.x]);
    return glm::dot(n, centre - vertices[t.x]) > 0.0f;
  };
  std::vector<Segment> out;
  for (const MeshEdge& e : edges)
    if (e.right < 0 || facing(e.left) != facing(e.right)) out.push_back({vertices[e.a], vertices[e.b]});
  return out;
}

namespace {

float cross2(float ax, float ay, float bx, float by) { return ax * by - ay * bx; }

}  // namespace

void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& silhouette, SilhouetteTerms& terms) {
  float depth[3];
  for (int i = 0; i < 3; ++i) depth[i] = glm::dot(v[size_t(i)] - p, l);
  const float lo = std::min({depth[0], depth[1], depth[2]}), hi = std::max({depth[0], depth[1], depth[2]});
  if (hi <= t_min || lo >= D) return;
  glm::vec2 q[3];
  for (int i = 0; i < 3; ++i) q[i] = {glm::dot(v[size_t(i)] - p, bu), glm::dot(v[size_t(i)] - p, bw)};
  const float area = cross2(q[1].x - q[0].x, q[1].y - q[0].y, q[2].x - q[0].x, q[2].y - q[0].y);
  if (area == 0.0f) return;  // edge-on: its neighbours cover it
  const float orient = area > 0.0f ? 1.0f : -1.0f;
  bool inside = true;
  for (int k = 0; k < 3; ++k) {
    const glm::vec2 a = q[k], b = q[(k + 1) % 3], e = b - a;
    if (orient * cross2(e.x, e.y, -a.x, -a.y) < 0.0f) inside = false;
    if (silhouette[size_t(k)]) add_projected_edge(a, b, depth[k], depth[(k + 1) % 3], t_min, D, R, p, l, bu, bw, terms);
  }
  if (!inside) return;
  // Where the ray meets the triangle's plane: it blocks the light's centre when that is between.
  const glm::vec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
  const float denom = glm::dot(n, l);
  float t = std::abs(denom) > 1e-12f * glm::length(n) ? glm::dot(v[0] - p, n) / denom : (lo + hi) / 2;
  t = std::clamp(t, lo, hi);
  if (t > t_min && t < D) terms.blocked = true;
}

float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette) {
  const auto [bu, bw] = orthonormal_basis(l);
  SilhouetteTerms terms;
  add_triangle_terms(p, l, bu, bw, t_min, D, R, v, silhouette, terms);
  return terms.visibility();
}

}  // namespace frameless
