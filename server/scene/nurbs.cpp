#include "scene/nurbs.h"

#include <cmath>
#include <fmt/format.h>
#include <glm/vec4.hpp>

#include "util/check.h"

namespace frameless {
namespace {

using Point = glm::dvec4;  // homogeneous: (w x, w y, w z, w)

// Inserts knot value x once into the curve (degree p, knots U, control points P).
void insert_knot(int p, std::vector<double>& U, std::vector<Point>& P, double x) {
  const int n = int(P.size());
  int k = p;  // the span: U[k] <= x < U[k + 1]; at most n, where x is the domain's end
  while (k < n && U[size_t(k + 1)] <= x) ++k;
  int s = 0;
  for (double u : U) s += u == x;
  std::vector<Point> Q(size_t(n + 1));
  for (int i = 0; i <= n; ++i) {
    if (i <= k - p) {
      Q[size_t(i)] = P[size_t(i)];
    } else if (i <= k - s) {
      double a = (x - U[size_t(i)]) / (U[size_t(i + p)] - U[size_t(i)]);
      Q[size_t(i)] = (1.0 - a) * P[size_t(i - 1)] + a * P[size_t(i)];
    } else {
      Q[size_t(i)] = P[size_t(i - 1)];
    }
  }
  U.insert(U.begin() + k + 1, x);
  P = std::move(Q);
}

// Inserts knots until every knot value of the domain [U[p], U[n]] has multiplicity p: each
// span is then a Bezier segment whose control points are P[k - p .. k].
void refine_to_bezier(int p, std::vector<double>& U, std::vector<std::vector<Point>>& lines) {
  const double lo = U[size_t(p)], hi = U[U.size() - size_t(p) - 1];
  std::vector<double> values;
  for (double u : U)
    if (u >= lo && u <= hi && (values.empty() || values.back() != u)) values.push_back(u);
  for (double x : values) {
    int m = 0;
    for (double u : U) m += u == x;
    for (; m < p; ++m) {
      std::vector<double> knots;
      for (auto& line : lines) {
        knots = U;
        insert_knot(p, knots, line, x);
      }
      U = knots;
    }
  }
}

// The (nonzero) basis functions N[span - p .. span] at x by Cox-de Boor, span found in U.
int basis(int p, const std::vector<double>& U, int n, double x, std::vector<double>& N) {
  int span = p;
  while (span + 1 < n && U[size_t(span + 1)] <= x) ++span;
  N.assign(size_t(p + 1), 0.0);
  std::vector<double> left(size_t(p + 1)), right(size_t(p + 1));
  N[0] = 1.0;
  for (int j = 1; j <= p; ++j) {
    left[size_t(j)] = x - U[size_t(span + 1 - j)];
    right[size_t(j)] = U[size_t(span + j)] - x;
    double saved = 0.0;
    for (int r = 0; r < j; ++r) {
      double temp = N[size_t(r)] / (right[size_t(r + 1)] + left[size_t(j - r)]);
      N[size_t(r)] = saved + right[size_t(r + 1)] * temp;
      saved = left[size_t(j - r)] * temp;
    }
    N[size_t(j)] = saved;
  }
  return span;
}

}  // namespace

std::optional<std::string> find_nurbs_problem(const NurbsSurface& s) {
  if (s.degree_u < 1 || s.degree_v < 1 || s.degree_u > 15 || s.degree_v > 15) return "degrees must be 1 to 15";
  if (s.count_u <= s.degree_u || s.count_v <= s.degree_v) return "needs more control points than its degree";
  if (s.points.size() != size_t(s.count_u) * size_t(s.count_v))
    return fmt::format("needs {} x {} = {} control points, has {}", s.count_u, s.count_v, s.count_u * s.count_v,
                       s.points.size());
  if (s.weights.size() != s.points.size())
    return fmt::format("needs one weight per control point ({}), has {}", s.points.size(), s.weights.size());
  for (double w : s.weights)
    if (!(w > 0.0) || !std::isfinite(w)) return "weights must be positive and finite";
  for (int dir = 0; dir < 2; ++dir) {
    const auto& U = dir == 0 ? s.knots_u : s.knots_v;
    int n = dir == 0 ? s.count_u : s.count_v, p = dir == 0 ? s.degree_u : s.degree_v;
    const char* name = dir == 0 ? "knots_u" : "knots_v";
    if (U.size() != size_t(n + p + 1)) return fmt::format("{} needs {} values, has {}", name, n + p + 1, U.size());
    for (size_t i = 0; i < U.size(); ++i) {
      if (!std::isfinite(U[i])) return fmt::format("{} must be finite", name);
      if (i > 0 && U[i] < U[i - 1]) return fmt::format("{} must not decrease", name);
    }
    if (!(U[size_t(n)] > U[size_t(p)])) return fmt::format("{} leave the surface no domain", name);
  }
  return std::nullopt;
}

std::vector<BezierPatch> to_bezier_patches(const NurbsSurface& s) {
  FRAMELESS_CHECK(!find_nurbs_problem(s));
  const int p = s.degree_u, q = s.degree_v;
  // Rows along u, refined; then columns along v of the refined grid, refined.
  std::vector<std::vector<Point>> rows(size_t(s.count_v));
  for (int j = 0; j < s.count_v; ++j)
    for (int i = 0; i < s.count_u; ++i) {
      size_t k = size_t(j * s.count_u + i);
      rows[size_t(j)].push_back(Point(glm::dvec3(s.points[k]) * s.weights[k], s.weights[k]));
    }
  std::vector<double> U = s.knots_u, V = s.knots_v;
  refine_to_bezier(p, U, rows);
  const int nu = int(rows[0].size());
  std::vector<std::vector<Point>> columns(static_cast<size_t>(nu));
  for (int i = 0; i < nu; ++i)
    for (int j = 0; j < s.count_v; ++j) columns[size_t(i)].push_back(rows[size_t(j)][size_t(i)]);
  refine_to_bezier(q, V, columns);
  const int nv = int(columns[0].size());

  const double u_lo = s.knots_u[size_t(p)], u_hi = s.knots_u[size_t(s.count_u)];
  const double v_lo = s.knots_v[size_t(q)], v_hi = s.knots_v[size_t(s.count_v)];
  std::vector<BezierPatch> patches;
  for (int l = q; l < nv; ++l) {
    // Only spans inside the domain (an unclamped vector has some outside it).
    if (!(V[size_t(l + 1)] > V[size_t(l)]) || V[size_t(l)] < v_lo || V[size_t(l + 1)] > v_hi) continue;
    for (int k = p; k < nu; ++k) {
      if (!(U[size_t(k + 1)] > U[size_t(k)]) || U[size_t(k)] < u_lo || U[size_t(k + 1)] > u_hi) continue;
      BezierPatch patch;
      patch.degree_u = p;
      patch.degree_v = q;
      for (int j = l - q; j <= l; ++j)
        for (int i = k - p; i <= k; ++i) patch.points.push_back(glm::vec4(columns[size_t(i)][size_t(j)]));
      patch.domain = glm::vec4((U[size_t(k)] - u_lo) / (u_hi - u_lo), (U[size_t(k + 1)] - u_lo) / (u_hi - u_lo),
                               (V[size_t(l)] - v_lo) / (v_hi - v_lo), (V[size_t(l + 1)] - v_lo) / (v_hi - v_lo));
      patches.push_back(std::move(patch));
    }
  }
  return patches;
}

glm::vec3 evaluate_nurbs(const NurbsSurface& s, double u, double v) {
  const int p = s.degree_u, q = s.degree_v;
  const double x = s.knots_u[size_t(p)] + u * (s.knots_u[size_t(s.count_u)] - s.knots_u[size_t(p)]);
  const double y = s.knots_v[size_t(q)] + v * (s.knots_v[size_t(s.count_v)] - s.knots_v[size_t(q)]);
  std::vector<double> Nu, Nv;
  int su = basis(p, s.knots_u, s.count_u, x, Nu), sv = basis(q, s.knots_v, s.count_v, y, Nv);
  Point sum(0.0);
  for (int j = 0; j <= q; ++j)
    for (int i = 0; i <= p; ++i) {
      size_t k = size_t((sv - q + j) * s.count_u + (su - p + i));
      sum += Nu[size_t(i)] * Nv[size_t(j)] * Point(glm::dvec3(s.points[k]) * s.weights[k], s.weights[k]);
    }
  return glm::vec3(glm::dvec3(sum) / sum.w);
}

namespace {

// The unit circle as a rational quadratic: 9 points, weights 1 and sqrt(1/2), 4 arcs.
const double kH = std::sqrt(0.5);
const double kCircleX[9] = {1, 1, 0, -1, -1, -1, 0, 1, 1};
const double kCircleY[9] = {0, 1, 1, 1, 0, -1, -1, -1, 0};
const double kCircleW[9] = {1, kH, 1, kH, 1, kH, 1, kH, 1};
const std::vector<double> kCircleKnots = {0, 0, 0, 0.25, 0.25, 0.5, 0.5, 0.75, 0.75, 1, 1, 1};

// Sweeps a profile (radial distance r, height h, weight) around the y axis.
NurbsSurface sweep(glm::vec3 center, const std::vector<glm::dvec3>& profile, const std::vector<double>& knots) {
  NurbsSurface s;
  s.degree_u = s.degree_v = 2;
  s.count_u = 9;
  s.count_v = int(profile.size());
  s.knots_u = kCircleKnots;
  s.knots_v = knots;
  for (const glm::dvec3& pr : profile)
    for (int i = 0; i < 9; ++i) {
      s.points.push_back(center + glm::vec3(float(pr.x * kCircleX[i]), float(pr.y), float(pr.x * kCircleY[i])));
      s.weights.push_back(pr.z * kCircleW[i]);
    }
  return s;
}

}  // namespace

NurbsSurface make_nurbs_sphere(glm::vec3 center, float radius) {
  const double r = radius;
  // The semicircle from the south pole to the north pole: 2 arcs.
  return sweep(center, {{0, -r, 1}, {r, -r, kH}, {r, 0, 1}, {r, r, kH}, {0, r, 1}}, {0, 0, 0, 0.5, 0.5, 1, 1, 1});
}

NurbsSurface make_nurbs_torus(glm::vec3 center, float major_radius, float minor_radius) {
  std::vector<glm::dvec3> profile;
  for (int i = 0; i < 9; ++i)
    profile.push_back({major_radius + minor_radius * kCircleX[i], minor_radius * kCircleY[i], kCircleW[i]});
  return sweep(center, profile, kCircleKnots);
}

}  // namespace frameless
