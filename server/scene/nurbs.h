#pragma once
// Rational NURBS surfaces of any degree and knot vector, and their split into rational Bezier
// patches by knot insertion (Boehm), which is how they are ray traced (spline_geometry.h).

#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <vector>

#include "scene/bezier_patch.h"

namespace frameless {

struct NurbsSurface {
  int degree_u = 3, degree_v = 3;
  int count_u = 4, count_v = 4;  // control points per direction
  std::vector<double> knots_u;   // count_u + degree_u + 1, non-decreasing
  std::vector<double> knots_v;
  std::vector<glm::vec3> points;  // count_u * count_v, u varying fastest
  std::vector<double> weights;    // same count, > 0
};

// What is wrong with a surface (sizes, knot order, weights, an empty domain), or nothing.
std::optional<std::string> find_nurbs_problem(const NurbsSurface& surface);

// The surface as rational Bezier patches, one per non-empty knot span pair; each patch's domain
// is its part of the surface's domain scaled to [0, 1]^2. The surface must have no problem.
std::vector<BezierPatch> to_bezier_patches(const NurbsSurface& surface);

// A point of the surface by de Boor's algorithm, (u, v) in [0, 1]^2 of its domain: the
// reference the patches are checked against.
glm::vec3 evaluate_nurbs(const NurbsSurface& surface, double u, double v);

// Exact quadric surfaces as rational quadratic NURBS: a sphere (a semicircle swept around the
// y axis) and a torus around the y axis (a circle swept around it).
NurbsSurface make_nurbs_sphere(glm::vec3 center, float radius);
NurbsSurface make_nurbs_torus(glm::vec3 center, float major_radius, float minor_radius);

}  // namespace frameless
