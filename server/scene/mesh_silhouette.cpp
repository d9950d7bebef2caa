#include "scene/mesh_silhouette.h"

#include <algorithm>
#include <cstring>
#include <numbers>
#include <unordered_map>

#include "util/orthonormal_basis.h"

namespace frameless {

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
    // A face with two corners in one place (a tessellated sphere's poles) has no area and no
    // side: it would name its one real edge twice and make it look like a border.
    if (weld[t.x] == weld[t.y] || weld[t.y] == weld[t.z] || weld[t.z] == weld[t.x]) continue;
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = weld[t[k]], b = weld[t[(k + 1) % 3]];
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

std::vector<bool> faces_toward(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                               glm::vec3 centre) {
  std::vector<bool> toward(triangles.size());
  for (size_t f = 0; f < triangles.size(); ++f) {
    const glm::uvec3& t = triangles[f];
    const glm::vec3 n = glm::cross(vertices[t.y] - vertices[t.x], vertices[t.z] - vertices[t.x]);
    toward[f] = glm::dot(n, centre - vertices[t.x]) > 0.0f;
  }
  return toward;
}

std::vector<Segment> silhouette_segments(const std::vector<glm::vec3>& vertices, const std::vector<glm::uvec3>& triangles,
                                         const std::vector<MeshEdge>& edges, glm::vec3 centre,
                                         const std::vector<bool>& toward) {
  std::vector<Segment> out;
  for (const MeshEdge& e : edges) {
    if (e.right >= 0 && toward[size_t(e.left)] == toward[size_t(e.right)]) continue;
    const glm::vec3 a = vertices[e.a], b = vertices[e.b];
    // Which side of the plane through the centre and the edge the mesh is on: told by the face
    // whose third vertex lies farthest from that plane (both lie on the same side).
    const glm::vec3 n = glm::cross(a - centre, b - centre);
    float side = 0.0f;
    for (int32_t f : {e.left, e.right}) {
      if (f < 0) continue;
      for (int k = 0; k < 3; ++k) {
        const float s = glm::dot(n, vertices[triangles[size_t(f)][k]] - centre);
        if (std::abs(s) > std::abs(side)) side = s;
      }
    }
    out.push_back(side >= 0.0f ? Segment{a, b} : Segment{b, a});
  }
  return out;
}

namespace {

float cross2(float ax, float ay, float bx, float by) { return ax * by - ay * bx; }

}  // namespace

void add_triangle_terms(glm::vec3 p, glm::vec3 l, glm::vec3 bu, glm::vec3 bw, float t_min, float D, float R,
                        const std::array<glm::vec3, 3>& v, const std::array<bool, 3>& edges, SilhouetteTerms& terms) {
  float depth[3];
  for (int i = 0; i < 3; ++i) depth[i] = glm::dot(v[size_t(i)] - p, l);
  const float lo = std::min({depth[0], depth[1], depth[2]}), hi = std::max({depth[0], depth[1], depth[2]});
  if (hi <= t_min || lo >= D) return;
  const glm::vec3 centre = p + D * l;
  for (int k = 0; k < 3; ++k) {
    if (!edges[size_t(k)]) continue;
    const glm::vec3 a = v[size_t(k)], b = v[size_t((k + 1) % 3)], third = v[size_t((k + 2) % 3)];
    const bool forward = glm::dot(glm::cross(a - centre, b - centre), third - centre) >= 0.0f;
    add_edge_term(p, l, bu, bw, t_min, D, D, R, forward ? a : b, forward ? b : a, terms);
  }
  glm::vec2 q[3];
  for (int i = 0; i < 3; ++i) q[i] = {glm::dot(v[size_t(i)] - p, bu), glm::dot(v[size_t(i)] - p, bw)};
  const float area = cross2(q[1].x - q[0].x, q[1].y - q[0].y, q[2].x - q[0].x, q[2].y - q[0].y);
  if (area == 0.0f) return;  // edge-on: its neighbours cover it
  const float orient = area > 0.0f ? 1.0f : -1.0f;
  for (int k = 0; k < 3; ++k) {
    const glm::vec2 a = q[k], b = q[(k + 1) % 3], e = b - a;
    if (orient * cross2(e.x, e.y, -a.x, -a.y) < 0.0f) return;
  }
  // Where the ray meets the triangle's plane: it blocks the light's centre when that is between.
  const glm::vec3 n = glm::cross(v[1] - v[0], v[2] - v[0]);
  const float denom = glm::dot(n, l);
  float t = std::abs(denom) > 1e-12f * glm::length(n) ? glm::dot(v[0] - p, n) / denom : (lo + hi) / 2;
  t = std::clamp(t, lo, hi);
  if (!(t > t_min && t < D)) return;
  // Turned toward the centre: the centre in front of its plane.
  if (glm::dot(n, centre - v[0]) > 0.0f)
    ++terms.front;
  else
    ++terms.back;
}

DiscSamples make_disc_samples() {
  DiscSamples s;
  const float golden = std::numbers::pi_v<float> * (3.0f - std::sqrt(5.0f));
  for (int j = 0; j < kDiscSamples; ++j) {
    const float r = std::sqrt((float(j) + 0.5f) / float(kDiscSamples)), angle = golden * float(j);
    s.x[size_t(j)] = r * std::cos(angle);
    s.y[size_t(j)] = r * std::sin(angle);
  }
  return s;
}

float triangle_penumbra(glm::vec3 p, glm::vec3 l, float t_min, float D, float R, const std::array<glm::vec3, 3>& v,
                        const std::array<bool, 3>& silhouette) {
  const auto [bu, bw] = orthonormal_basis(l);
  SilhouetteTerms terms;
  add_triangle_terms(p, l, bu, bw, t_min, D, R, v, silhouette, terms);
  return terms.visibility();
}

}  // namespace frameless
