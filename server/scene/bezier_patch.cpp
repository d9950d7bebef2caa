#include "scene/bezier_patch.h"

#include <glm/geometric.hpp>
#include <glm/mat4x4.hpp>

#include "util/check.h"

namespace frameless {
namespace {

// The largest degree a patch may have (the .bpt and NURBS readers check it).
constexpr int kMaxDegree = 15;

// b[0..n] = Bernstein polynomials of degree n at t; db (if not null) their derivatives. The
// arrays live on the calling thread's stack: per-thread scratch, no allocation, no sharing.
// Raises b[0..k-1] (Bernstein polynomials of degree k - 1 at t) to degree k in place.
void raise_degree(float* b, int k, float t) {
  float carry = 0.0f;
  for (int i = 0; i < k; ++i) {
    float old = b[i];
    b[i] = carry + (1.0f - t) * old;
    carry = t * old;
  }
  b[k] = carry;
}

void bernstein(int n, float t, float* b, float* db) {
  b[0] = 1.0f;
  // Degree n - 1 first: the derivatives are n (B_{i-1}^{n-1} - B_i^{n-1}).
  for (int k = 1; k < n; ++k) raise_degree(b, k, t);
  if (db) {
    for (int i = 0; i <= n; ++i) db[i] = n > 0 ? float(n) * ((i > 0 ? b[i - 1] : 0.0f) - (i < n ? b[i] : 0.0f)) : 0.0f;
  }
  if (n > 0) raise_degree(b, n, t);
}

// One de Casteljau split of points[first + k * stride], k = 0..n, at t: left and right halves.
void split(const glm::vec4* in, int n, int stride, float t, std::vector<glm::vec4>& left,
           std::vector<glm::vec4>& right) {
  std::vector<glm::vec4> work(size_t(n + 1));
  for (int k = 0; k <= n; ++k) work[size_t(k)] = in[k * stride];
  left.resize(size_t(n + 1));
  right.resize(size_t(n + 1));
  for (int level = 0; level <= n; ++level) {
    left[size_t(level)] = work[0];
    right[size_t(n - level)] = work[size_t(n - level)];
    for (int k = 0; k < n - level; ++k) work[size_t(k)] = (1.0f - t) * work[size_t(k)] + t * work[size_t(k + 1)];
  }
}

// The part [a, b] of every row (direction u) or column (direction v).
BezierPatch restrict_direction(const BezierPatch& p, bool along_u, float a, float b) {
  BezierPatch out = p;
  const int n = along_u ? p.degree_u : p.degree_v;
  const int lines = along_u ? p.rows() : p.columns();
  const int stride = along_u ? 1 : p.columns();
  std::vector<glm::vec4> left, right, tail_left, tail_right;
  for (int line = 0; line < lines; ++line) {
    const glm::vec4* first = &p.points[size_t(along_u ? line * p.columns() : line)];
    // Keep [a, 1], then the [0, (b - a) / (1 - a)] of that.
    split(first, n, stride, a, left, right);
    float t = a < 1.0f ? (b - a) / (1.0f - a) : 1.0f;
    split(right.data(), n, 1, t, tail_left, tail_right);
    for (int k = 0; k <= n; ++k) out.points[size_t((along_u ? line * p.columns() : line) + k * stride)] = tail_left[size_t(k)];
  }
  return out;
}

}  // namespace

glm::vec3 evaluate(const BezierPatch& patch, float u, float v) {
  FRAMELESS_CHECK(patch.degree_u <= kMaxDegree && patch.degree_v <= kMaxDegree);
  float bu[kMaxDegree + 1], bv[kMaxDegree + 1];
  bernstein(patch.degree_u, u, bu, nullptr);
  bernstein(patch.degree_v, v, bv, nullptr);
  const glm::vec4* net = patch.points.data();
  const int columns = patch.columns();
  glm::vec4 p(0.0f);
  for (int j = 0; j < patch.rows(); ++j) {
    glm::vec4 row(0.0f);
    for (int i = 0; i < columns; ++i) row += bu[i] * net[j * columns + i];
    p += bv[j] * row;
  }
  return glm::vec3(p) / p.w;
}

PatchPoint evaluate_with_derivatives(const BezierPatch& patch, float u, float v) {
  FRAMELESS_CHECK(patch.degree_u <= kMaxDegree && patch.degree_v <= kMaxDegree);
  float bu[kMaxDegree + 1], dbu[kMaxDegree + 1], bv[kMaxDegree + 1], dbv[kMaxDegree + 1];
  bernstein(patch.degree_u, u, bu, dbu);
  bernstein(patch.degree_v, v, bv, dbv);
  const glm::vec4* net = patch.points.data();
  const int columns = patch.columns();
  glm::vec4 p(0.0f), pu(0.0f), pv(0.0f);
  for (int j = 0; j < patch.rows(); ++j) {
    glm::vec4 row(0.0f), row_du(0.0f);
    for (int i = 0; i < columns; ++i) {
      row += bu[i] * net[j * columns + i];
      row_du += dbu[i] * net[j * columns + i];
    }
    p += bv[j] * row;
    pu += bv[j] * row_du;
    pv += dbv[j] * row;
  }
  PatchPoint out;
  out.position = glm::vec3(p) / p.w;
  // The quotient rule on (w S) / w.
  out.du = (glm::vec3(pu) - out.position * pu.w) / p.w;
  out.dv = (glm::vec3(pv) - out.position * pv.w) / p.w;
  return out;
}

BezierPatch sub_patch(const BezierPatch& patch, float u0, float u1, float v0, float v1) {
  FRAMELESS_CHECK(u0 < u1 && v0 < v1);
  BezierPatch out = restrict_direction(restrict_direction(patch, true, u0, u1), false, v0, v1);
  const glm::vec4& d = patch.domain;
  out.domain = {d.x + (d.y - d.x) * u0, d.x + (d.y - d.x) * u1, d.z + (d.w - d.z) * v0, d.z + (d.w - d.z) * v1};
  return out;
}

Bounds control_bounds(const BezierPatch& patch) {
  Bounds b;
  for (const glm::vec4& p : patch.points) b.extend(glm::vec3(p) / p.w);
  return b;
}

void transform_patch(BezierPatch& patch, const glm::mat4& m) {
  for (glm::vec4& p : patch.points) {
    glm::vec3 euclidean = glm::vec3(m * glm::vec4(glm::vec3(p) / p.w, 1.0f));
    p = glm::vec4(euclidean * p.w, p.w);
  }
}

TriangleMesh tessellate(const std::vector<BezierPatch>& patches, int n) {
  FRAMELESS_CHECK(n >= 1);
  TriangleMesh mesh;
  for (const BezierPatch& patch : patches) {
    const uint32_t base = uint32_t(mesh.vertices.size());
    for (int j = 0; j <= n; ++j)
      for (int i = 0; i <= n; ++i) {
        float u = float(i) / float(n), v = float(j) / float(n);
        PatchPoint p = evaluate_with_derivatives(patch, u, v);
        glm::vec3 normal = glm::cross(p.du, p.dv);
        if (!(glm::length(normal) > 1e-12f)) {
          // A degenerate edge (the teapot's lid and bottom): the normal a little way in.
          PatchPoint q = evaluate_with_derivatives(patch, 0.5f + 0.999f * (u - 0.5f), 0.5f + 0.999f * (v - 0.5f));
          normal = glm::cross(q.du, q.dv);
        }
        mesh.vertices.push_back(p.position);
        mesh.normals.push_back(glm::length(normal) > 0.0f ? glm::normalize(normal) : glm::vec3(0, 0, 1));
        const glm::vec4& d = patch.domain;
        mesh.uvs.emplace_back(d.x + (d.y - d.x) * u, d.z + (d.w - d.z) * v);
      }
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        uint32_t a = base + uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1) + 1, d = a + uint32_t(n + 1);
        mesh.triangles.push_back({a, b, c});
        mesh.triangles.push_back({a, c, d});
      }
  }
  return mesh;
}

}  // namespace frameless
