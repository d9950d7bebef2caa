#include "scene/spline_geometry.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

#include "embree/user_geometry.h"
#include "util/check.h"
#include "util/orthonormal_basis.h"

namespace frameless {
namespace {

constexpr int kMaxIterations = 10;
// Leaves overlap by this fraction of their width on every side.
constexpr float kOverlap = 0.05f;

bool ray_box(const Bounds& b, glm::vec3 origin, glm::vec3 inverse, float t_min, float t_max, float& t_enter) {
  glm::vec3 t0 = (b.lower - origin) * inverse, t1 = (b.upper - origin) * inverse;
  glm::vec3 near = glm::min(t0, t1), far = glm::max(t0, t1);
  float enter = std::max({near.x, near.y, near.z, t_min});
  float leave = std::min({far.x, far.y, far.z, t_max});
  // NaNs (a zero direction component on a box face) compare false: such rays are kept.
  if (enter > leave * 1.0000001f) return false;
  t_enter = enter;
  return true;
}

// Solves F(u, v) = (n1 . (S - o), n2 . (S - o)) = 0 from (u, v): the true Jacobian at the start,
// Broyden's rank-one updates after that, so each step costs one evaluation of S alone.
bool broyden(const BezierPatch& patch, glm::vec3 o, glm::vec3 n1, glm::vec3 n2, float tolerance, float lo_u,
             float lo_v, float w, float& u, float& v, glm::vec3& point, int& steps) {
  PatchPoint start = evaluate_with_derivatives(patch, u, v);
  glm::vec3 r = start.position - o;
  float F0 = glm::dot(n1, r), F1 = glm::dot(n2, r);
  float J00 = glm::dot(n1, start.du), J01 = glm::dot(n1, start.dv);
  float J10 = glm::dot(n2, start.du), J11 = glm::dot(n2, start.dv);
  while (steps < kMaxIterations) {
    float det = J00 * J11 - J01 * J10;
    if (!(std::abs(det) > 1e-30f)) return false;
    float du = -(J11 * F0 - J01 * F1) / det, dv = -(-J10 * F0 + J00 * F1) / det;
    u += du;
    v += dv;
    ++steps;
    // Wandered off to another leaf's business (or diverged): give up here.
    if (!(u > lo_u - w && u < lo_u + 2 * w && v > lo_v - w && v < lo_v + 2 * w)) return false;
    point = evaluate(patch, u, v);
    r = point - o;
    float G0 = glm::dot(n1, r), G1 = glm::dot(n2, r);
    if (std::abs(G0) + std::abs(G1) < tolerance) return true;
    // Broyden's update: J += (dF - J dx) dx^T / (dx . dx).
    float dx2 = du * du + dv * dv;
    if (!(dx2 > 0.0f)) return false;
    float e0 = (G0 - F0 - (J00 * du + J01 * dv)) / dx2, e1 = (G1 - F1 - (J10 * du + J11 * dv)) / dx2;
    J00 += e0 * du, J01 += e0 * dv, J10 += e1 * du, J11 += e1 * dv;
    F0 = G0, F1 = G1;
  }
  return false;
}

}  // namespace

SplineStats& thread_spline_stats() {
  thread_local SplineStats stats;
  return stats;
}

SplineSurfaces::SplineSurfaces(std::vector<BezierPatch> patches, int depth) : patches_(std::move(patches)), depth_(depth) {
  FRAMELESS_CHECK(depth >= 0 && depth <= 8);
  const int n = 1 << depth;
  for (const BezierPatch& patch : patches_) {
    Tree tree;
    tree.levels.resize(size_t(depth + 1));
    for (int k = 0; k <= depth; ++k) tree.levels[size_t(k)].resize(size_t(1) << (2 * k));
    // Leaves from the refined nets over their overlapping intervals, then unions bottom up.
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) {
        float w = 1.0f / float(n), margin = kOverlap * w;
        float u0 = std::max(0.0f, float(i) * w - margin), u1 = std::min(1.0f, float(i + 1) * w + margin);
        float v0 = std::max(0.0f, float(j) * w - margin), v1 = std::min(1.0f, float(j + 1) * w + margin);
        Bounds b = control_bounds(sub_patch(patch, u0, u1, v0, v1));
        // A hair larger, for the float rounding of the subdivision.
        glm::vec3 pad(1e-5f * b.diagonal() + 1e-7f);
        b.lower -= pad;
        b.upper += pad;
        tree.levels[size_t(depth)][size_t(j * n + i)] = b;
      }
    for (int k = depth - 1; k >= 0; --k) {
      const int side = 1 << k;
      for (int j = 0; j < side; ++j)
        for (int i = 0; i < side; ++i) {
          Bounds b;
          for (int c = 0; c < 4; ++c)
            b.extend(tree.levels[size_t(k + 1)][size_t((2 * j + c / 2) * 2 * side + 2 * i + c % 2)]);
          tree.levels[size_t(k)][size_t(j * side + i)] = b;
        }
    }
    tolerance_.push_back(1e-6f * tree.levels[0][0].diagonal() +
                         4e-7f * glm::max(glm::length(tree.levels[0][0].lower), glm::length(tree.levels[0][0].upper)));
    trees_.push_back(std::move(tree));
  }
}

bool SplineSurfaces::intersect(size_t index, glm::vec3 o, glm::vec3 d, float t_min, float t_max, SplineHit& hit) const {
  const BezierPatch& patch = patches_[index];
  const Tree& tree = trees_[index];
  const glm::vec3 inverse = 1.0f / d;
  // The ray as two planes through it: F(u, v) = (n1 . (S - o), n2 . (S - o)) = 0.
  const auto [n1, n2] = orthonormal_basis(d);
  const float tolerance = tolerance_[index];
  SplineStats& stats = thread_spline_stats();
  bool found = false;

  struct Node {
    int level, i, j;
    float enter;
  };
  Node stack[64];
  int top = 0;
  float enter;
  if (!ray_box(tree.levels[0][0], o, inverse, t_min, t_max, enter)) return false;
  stack[top++] = {0, 0, 0, enter};
  while (top > 0) {
    Node node = stack[--top];
    if (node.enter > t_max) continue;  // a nearer hit was found since it was pushed
    if (node.level < depth_) {
      Node children[4];
      int count = 0;
      const int side = 1 << (node.level + 1);
      for (int c = 0; c < 4; ++c) {
        int ci = 2 * node.i + c % 2, cj = 2 * node.j + c / 2;
        if (ray_box(tree.levels[size_t(node.level + 1)][size_t(cj * side + ci)], o, inverse, t_min, t_max, enter))
          children[count++] = {node.level + 1, ci, cj, enter};
      }
      // Farthest pushed first, so the nearest is tried first.
      for (int a = 1; a < count; ++a)
        for (int b = a; b > 0 && children[b - 1].enter < children[b].enter; --b) std::swap(children[b - 1], children[b]);
      for (int c = 0; c < count; ++c) stack[top++] = children[c];
      continue;
    }
    // A leaf: Broyden's method from the middle of its interval. Should that fail (a fold) or
    // meet the surface at a grazing angle (where a second, nearer root may sit in the same
    // leaf), from the middles of its four quarters too; the nearest solution wins.
    const float w = 1.0f / float(1 << depth_);
    const float lo_u = float(node.i) * w, lo_v = float(node.j) * w;
    const float margin = kOverlap * w;
    bool any = false;
    float best_t = t_max, best_u = 0, best_v = 0;
    glm::vec3 best_normal(0.0f);
    for (int attempt = 0; attempt < 5; ++attempt) {
      float u = lo_u + (attempt == 0 ? 0.5f : float(0.25 + 0.5 * ((attempt - 1) % 2))) * w;
      float v = lo_v + (attempt == 0 ? 0.5f : float(0.25 + 0.5 * ((attempt - 1) / 2))) * w;
      int steps = 0;
      glm::vec3 point;
      bool ok = broyden(patch, o, n1, n2, tolerance, lo_u, lo_v, w, u, v, point, steps);
      // The leaf's own part of the surface (with the overlap), inside the patch.
      ok = ok && u >= lo_u - margin && u <= lo_u + w + margin && v >= lo_v - margin && v <= lo_v + w + margin &&
           u >= -1e-5f && u <= 1.0f + 1e-5f && v >= -1e-5f && v <= 1.0f + 1e-5f;
      ++stats.solves;
      stats.iterations += uint64_t(steps);
      if (ok) ++stats.converged, stats.converged_iterations += uint64_t(steps);
      float t = ok ? glm::dot(d, point - o) : 0.0f;
      if (ok && t > t_min && t < best_t) {
        u = std::clamp(u, 0.0f, 1.0f);
        v = std::clamp(v, 0.0f, 1.0f);
        PatchPoint at = evaluate_with_derivatives(patch, u, v);
        glm::vec3 normal = glm::cross(at.du, at.dv);
        if (!(glm::length(normal) > 1e-20f)) {
          // A degenerate edge: the normal a little way toward the patch's middle.
          PatchPoint in = evaluate_with_derivatives(patch, 0.5f + 0.999f * (u - 0.5f), 0.5f + 0.999f * (v - 0.5f));
          normal = glm::cross(in.du, in.dv);
        }
        if (glm::length(normal) > 0.0f) {
          any = true;
          best_t = t, best_u = u, best_v = v, best_normal = normal;
        }
      }
      if (attempt == 0 && any && std::abs(glm::dot(d, glm::normalize(best_normal))) > 0.25f) break;
    }
    if (!any) continue;
    const float t = best_t, u = best_u, v = best_v;
    const glm::vec3 normal = best_normal;
    hit = {t, u, v, normal};
    t_max = t;
    found = true;
  }
  return found;
}

namespace {

void spline_intersect(const RTCIntersectFunctionNArguments* args) {
  const auto& self = *static_cast<const SplineSurfaces*>(args->geometryUserPtr);
  embree::intersect_each(args, [&](glm::vec3 o, glm::vec3 d, float t_near, float t_far, embree::UserHit& hit) {
    SplineHit h;
    if (!self.intersect(args->primID, o, d, t_near, t_far, h)) return false;
    const glm::vec4& domain = self.patch(args->primID).domain;
    hit.t = h.t;
    hit.normal = h.normal;
    hit.uv = {domain.x + (domain.y - domain.x) * h.u, domain.z + (domain.w - domain.z) * h.v};
    return true;
  });
}

void spline_occluded(const RTCOccludedFunctionNArguments* args) {
  const auto& self = *static_cast<const SplineSurfaces*>(args->geometryUserPtr);
  embree::occluded_each(args, [&](glm::vec3 o, glm::vec3 d, float t_near, float t_far, embree::UserHit&) {
    SplineHit h;
    return self.intersect(args->primID, o, d, t_near, t_far, h);
  });
}

}  // namespace

RTCGeometry SplineSurfaces::make_geometry(RTCDevice device) const {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(g, unsigned(patches_.size()));
  rtcSetGeometryUserData(g, const_cast<SplineSurfaces*>(this));
  rtcSetGeometryBoundsFunction(
      g,
      [](const RTCBoundsFunctionArguments* args) {
        const auto& self = *static_cast<const SplineSurfaces*>(args->geometryUserPtr);
        const Bounds& b = self.patch_bounds(args->primID);
        *args->bounds_o = {b.lower.x, b.lower.y, b.lower.z, 0.0f, b.upper.x, b.upper.y, b.upper.z, 0.0f};
      },
      nullptr);
  rtcSetGeometryIntersectFunction(g, spline_intersect);
  rtcSetGeometryOccludedFunction(g, spline_occluded);
  rtcCommitGeometry(g);
  return g;
}

}  // namespace frameless
