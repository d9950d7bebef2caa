#pragma once
// Rational tensor-product Bezier patches of any degree: the form every spline surface takes
// here (NURBS are split into them by knot insertion, scene/nurbs.h). Evaluation with first
// derivatives, de Casteljau subdivision of the control net (for the bounding hierarchy of
// section 3.3) and tessellation (for comparisons with triangle meshes).

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <glm/mat4x4.hpp>
#include <glm/vec4.hpp>
#include <vector>

#include "scene/triangle_mesh.h"
#include "scene/scene.h"

namespace frameless {

struct BezierPatch {
  int degree_u = 3;
  int degree_v = 3;
  // Homogeneous control points (w x, w y, w z, w), w > 0, u varying fastest:
  // index = j * (degree_u + 1) + i.
  std::vector<glm::vec4> points;
  // The part of its surface's parameter square [0, 1]^2 this patch covers (u0, u1, v0, v1),
  // which is what textures see.
  glm::vec4 domain{0.0f, 1.0f, 0.0f, 1.0f};

  int columns() const { return degree_u + 1; }
  int rows() const { return degree_v + 1; }
  const glm::vec4& at(int i, int j) const { return points[size_t(j * columns() + i)]; }
};

// A point and its partial derivatives at (u, v) in [0, 1]^2 of the patch.
struct PatchPoint {
  glm::vec3 position{0.0f};
  glm::vec3 du{0.0f};
  glm::vec3 dv{0.0f};
};

// The basis functions go in scratch arrays on the calling thread's stack: no allocation, no
// sharing between threads. Degrees up to 15.
glm::vec3 evaluate(const BezierPatch& patch, float u, float v);
PatchPoint evaluate_with_derivatives(const BezierPatch& patch, float u, float v);

// The sub-patch over [u0, u1] x [v0, v1] (de Casteljau on the homogeneous net).
BezierPatch sub_patch(const BezierPatch& patch, float u0, float u1, float v0, float v1);

// Bounds of the projected control points, which contain the patch (positive weights).
Bounds control_bounds(const BezierPatch& patch);

// An affine transform of the control points (a rational patch's shape follows exactly).
void transform_patch(BezierPatch& patch, const glm::mat4& m);

// Every patch evaluated on an n x n grid of quads: positions, normals from the derivatives and
// the patches' texture (u, v).
TriangleMesh tessellate(const std::vector<BezierPatch>& patches, int n);

}  // namespace frameless
