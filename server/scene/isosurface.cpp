#include "scene/isosurface.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <limits>

#include "embree/user_geometry.h"
#include "scene/scene_state.h"
#include "util/check.h"

namespace frameless {
namespace {

constexpr int kBranching = 4;  // macrocells per axis grouped by the level above

// f(s) = a s^3 + b s^2 + c s + d.
struct Cubic {
  double a = 0, b = 0, c = 0, d = 0;
  double operator()(double s) const { return ((a * s + b) * s + c) * s + d; }
};

// The first root of f in [lo, hi] where f changes sign over the interval (f(lo) f(hi) < 0):
// regula falsi with the Illinois modification, which keeps the bracket and converges
// superlinearly.
double refine_root(const Cubic& f, double lo, double hi, double f_lo, double f_hi) {
  int side = 0;
  for (int i = 0; i < 80; ++i) {
    double s = (lo * f_hi - hi * f_lo) / (f_hi - f_lo);
    if (!(s > lo && s < hi)) s = 0.5 * (lo + hi);
    double fs = f(s);
    if (fs == 0.0 || hi - lo <= 1e-13 * (1.0 + std::abs(hi))) return s;
    if ((fs < 0) == (f_lo < 0)) {
      lo = s, f_lo = fs;
      if (side == -1) f_hi *= 0.5;
      side = -1;
    } else {
      hi = s, f_hi = fs;
      if (side == 1) f_lo *= 0.5;
      side = 1;
    }
  }
  return 0.5 * (lo + hi);
}

// The smallest root of f in (min_s, length], or a negative number when none: the interval is
// cut at f's extrema into monotone pieces, and the first piece whose ends differ in sign (or
// that starts on a root) holds it.
double first_root(const Cubic& f, double min_s, double length) {
  double cuts[4] = {0.0, length, length, length};
  int n = 1;
  // f'(s) = 3a s^2 + 2b s + c.
  const double qa = 3.0 * f.a, qb = 2.0 * f.b, qc = f.c;
  double roots[2];
  int found = 0;
  if (std::abs(qa) > 1e-300) {
    double disc = qb * qb - 4.0 * qa * qc;
    if (disc >= 0.0) {
      double sq = std::sqrt(disc);
      // The numerically stable pair.
      double q = -0.5 * (qb + (qb >= 0 ? sq : -sq));
      roots[found++] = q / qa;
      if (q != 0.0) roots[found++] = qc / q;
    }
  } else if (std::abs(qb) > 1e-300) {
    roots[found++] = -qc / qb;
  }
  if (found == 2 && roots[0] > roots[1]) std::swap(roots[0], roots[1]);
  for (int i = 0; i < found; ++i)
    if (roots[i] > 0.0 && roots[i] < length) cuts[n++] = roots[i];
  cuts[n++] = length;
  double lo = cuts[0], f_lo = f(lo);
  for (int i = 1; i < n; ++i) {
    double hi = cuts[i], f_hi = f(hi);
    if (f_lo == 0.0 && lo > min_s) return lo;
    if ((f_lo < 0.0 && f_hi > 0.0) || (f_lo > 0.0 && f_hi < 0.0)) {
      double s = refine_root(f, lo, hi, f_lo, f_hi);
      if (s > min_s) return s;
    }
    lo = hi, f_lo = f_hi;
  }
  if (f_lo == 0.0 && lo > min_s) return lo;
  return -1.0;
}

}  // namespace

IsosurfaceStats& thread_isosurface_stats() {
  thread_local IsosurfaceStats stats;
  return stats;
}

struct Isosurface::Walk {
  glm::dvec3 origin, direction;  // in index space: a sample per unit, sample (0, 0, 0) at 0
  double t_min, t_max;
  float isovalue;
  Traversal traversal;
  IsosurfaceStats* stats;
  // The hit.
  double t = 0;
  glm::ivec3 cell{0};
  glm::dvec3 local{0.0};
};

Isosurface::Isosurface(ScalarVolume volume, glm::vec3 lower, glm::vec3 upper, float isovalue, Inside inside,
                       size_t index)
    : volume_(std::move(volume)), lower_(lower), upper_(upper), isovalue_(isovalue), inside_(inside), index_(index) {
  FRAMELESS_CHECK(volume_.size.x >= 2 && volume_.size.y >= 2 && volume_.size.z >= 2);
  FRAMELESS_CHECK(volume_.values.size() == volume_.sample_count());
  for (int a = 0; a < 3; ++a) FRAMELESS_CHECK(upper_[a] > lower_[a]);
  cells_ = volume_.size - 1;
  to_index_ = glm::vec3(cells_) / (upper_ - lower_);
  range_ = volume_.range();
  // Level 1 from the samples: a macrocell of cells [4i, 4i + 4) spans samples 4i .. 4i + 4.
  glm::ivec3 below = cells_;
  int width = 1;  // cells per macrocell of the level below, per axis
  do {
    width *= kBranching;
    Level level;
    level.size = (below + kBranching - 1) / kBranching;
    level.bounds.assign(size_t(level.size.x) * size_t(level.size.y) * size_t(level.size.z),
                        glm::vec2(HUGE_VALF, -HUGE_VALF));
    for (int z = 0; z < level.size.z; ++z)
      for (int y = 0; y < level.size.y; ++y)
        for (int x = 0; x < level.size.x; ++x) {
          glm::vec2 b(HUGE_VALF, -HUGE_VALF);
          if (levels_.empty()) {
            const glm::ivec3 s0 = glm::ivec3(x, y, z) * width;
            const glm::ivec3 s1 = glm::min(s0 + width, cells_);
            for (int k = s0.z; k <= s1.z; ++k)
              for (int j = s0.y; j <= s1.y; ++j)
                for (int i = s0.x; i <= s1.x; ++i) {
                  const float v = volume_.at(i, j, k);
                  b = {std::min(b.x, v), std::max(b.y, v)};
                }
          } else {
            const Level& child = levels_.back();
            const glm::ivec3 c0 = glm::ivec3(x, y, z) * kBranching;
            const glm::ivec3 c1 = glm::min(c0 + kBranching, child.size);
            for (int k = c0.z; k < c1.z; ++k)
              for (int j = c0.y; j < c1.y; ++j)
                for (int i = c0.x; i < c1.x; ++i) {
                  const glm::vec2 cb =
                      child.bounds[(size_t(k) * size_t(child.size.y) + size_t(j)) * size_t(child.size.x) + size_t(i)];
                  b = {std::min(b.x, cb.x), std::max(b.y, cb.y)};
                }
          }
          level.bounds[(size_t(z) * size_t(level.size.y) + size_t(y)) * size_t(level.size.x) + size_t(x)] = b;
        }
    below = level.size;
    levels_.push_back(std::move(level));
  } while (std::max({below.x, below.y, below.z}) > kBranching);
}

Bounds Isosurface::bounds() const {
  Bounds b;
  b.extend(lower_);
  b.extend(upper_);
  return b;
}

float Isosurface::value_at(glm::vec3 world) const {
  glm::vec3 p = glm::clamp((world - lower_) * to_index_, glm::vec3(0.0f), glm::vec3(cells_));
  glm::ivec3 c = glm::min(glm::ivec3(glm::floor(p)), cells_ - 1);
  glm::vec3 f = p - glm::vec3(c);
  float v = 0.0f;
  for (int corner = 0; corner < 8; ++corner) {
    const int i = corner & 1, j = (corner >> 1) & 1, k = corner >> 2;
    v += volume_.at(c.x + i, c.y + j, c.z + k) * (i ? f.x : 1 - f.x) * (j ? f.y : 1 - f.y) * (k ? f.z : 1 - f.z);
  }
  return v;
}

bool Isosurface::intersect(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, float isovalue,
                           IsosurfaceHit& hit, Traversal traversal) const {
  IsosurfaceStats& stats = thread_isosurface_stats();
  ++stats.rays;
  Walk walk;
  walk.origin = glm::dvec3((origin - lower_) * to_index_);
  walk.direction = glm::dvec3(direction * to_index_);
  walk.t_min = t_min;
  walk.t_max = t_max;
  walk.isovalue = isovalue;
  walk.traversal = traversal;
  walk.stats = &stats;
  if (!(isovalue >= range_.x && isovalue <= range_.y)) return false;  // NaN included
  // The ray against the box of the samples, [0, cells] in index space.
  double t0 = t_min, t1 = t_max;
  for (int a = 0; a < 3; ++a) {
    const double o = walk.origin[a], d = walk.direction[a];
    if (d == 0.0) {
      if (o < 0.0 || o > double(cells_[a])) return false;
      continue;
    }
    double near = (0.0 - o) / d, far = (double(cells_[a]) - o) / d;
    if (near > far) std::swap(near, far);
    t0 = std::max(t0, near);
    t1 = std::min(t1, far);
  }
  if (!(t0 <= t1)) return false;
  const bool found = traversal == Traversal::every_cell
                         ? march(walk, 0, glm::ivec3(0), cells_, t0, t1)
                         : march(walk, int(levels_.size()), glm::ivec3(0), levels_.back().size, t0, t1);
  if (!found) return false;
  glm::vec3 g = gradient_at(walk.cell, walk.local) * to_index_;  // d value / d world
  if (inside_ == Inside::above) g = -g;
  float length = glm::length(g);
  hit.t = float(walk.t);
  hit.normal = length > 0.0f && std::isfinite(length) ? g / length : -glm::normalize(direction);
  return true;
}

bool Isosurface::march(Walk& walk, int level, glm::ivec3 lo, glm::ivec3 hi, double t0, double t1) const {
  const double width = double(1 << (2 * level));  // cells per axis of one of this level's
  const glm::dvec3& o = walk.origin;
  const glm::dvec3& d = walk.direction;
  const glm::dvec3 p = o + t0 * d;
  glm::ivec3 cell, step;
  glm::dvec3 next, delta;
  for (int a = 0; a < 3; ++a) {
    cell[a] = std::clamp(int(std::floor(p[a] / width)), lo[a], hi[a] - 1);
    if (d[a] > 0.0) {
      step[a] = 1;
      next[a] = ((cell[a] + 1) * width - o[a]) / d[a];
      delta[a] = width / d[a];
    } else if (d[a] < 0.0) {
      step[a] = -1;
      next[a] = (cell[a] * width - o[a]) / d[a];
      delta[a] = -width / d[a];
    } else {
      step[a] = 0;
      next[a] = delta[a] = HUGE_VAL;
    }
  }
  const Level* this_level = level > 0 ? &levels_[size_t(level - 1)] : nullptr;
  const glm::ivec3 child_size = level > 1 ? levels_[size_t(level - 2)].size : cells_;
  double t = t0;
  for (;;) {
    const int a = next.x < next.y ? (next.x < next.z ? 0 : 2) : (next.y < next.z ? 1 : 2);
    const double t_exit = std::min(next[a], t1);
    if (t_exit >= t) {
      if (level == 0) {
        if (solve_cell(walk, cell, t, t_exit)) return true;
      } else {
        const glm::vec2 b = this_level->bounds[(size_t(cell.z) * size_t(this_level->size.y) + size_t(cell.y)) *
                                                   size_t(this_level->size.x) +
                                               size_t(cell.x)];
        if (walk.isovalue >= b.x && walk.isovalue <= b.y) {
          const glm::ivec3 c0 = cell * kBranching;
          if (march(walk, level - 1, c0, glm::min(c0 + kBranching, child_size), t, t_exit)) return true;
        }
      }
    }
    if (next[a] >= t1) return false;
    t = next[a];
    cell[a] += step[a];
    next[a] += delta[a];
    if (cell[a] < lo[a] || cell[a] >= hi[a]) return false;
  }
}

bool Isosurface::solve_cell(Walk& walk, glm::ivec3 cell, double t0, double t1) const {
  ++walk.stats->cells_visited;
  double c[8];
  float lo = HUGE_VALF, hi = -HUGE_VALF;
  for (int corner = 0; corner < 8; ++corner) {
    const float v = volume_.at(cell.x + (corner & 1), cell.y + ((corner >> 1) & 1), cell.z + (corner >> 2));
    c[corner] = v;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  if (!(walk.isovalue >= lo && walk.isovalue <= hi)) return false;
  ++walk.stats->cells_solved;
  // The ray from its entry into the cell, in the cell's [0, 1]^3: q(s) = a + s d.
  const glm::dvec3 a = walk.origin + t0 * walk.direction - glm::dvec3(cell);
  const glm::dvec3& d = walk.direction;
  // Each corner's weight is a product of three linear factors (p0 + p1 s): (1 - q) or q per axis.
  Cubic f;
  for (int corner = 0; corner < 8; ++corner) {
    double p0[3], p1[3];
    for (int axis = 0; axis < 3; ++axis) {
      const bool upper = (corner >> axis) & 1;
      p0[axis] = upper ? a[axis] : 1.0 - a[axis];
      p1[axis] = upper ? d[axis] : -d[axis];
    }
    const double w = c[corner];
    f.d += w * p0[0] * p0[1] * p0[2];
    f.c += w * (p1[0] * p0[1] * p0[2] + p0[0] * p1[1] * p0[2] + p0[0] * p0[1] * p1[2]);
    f.b += w * (p1[0] * p1[1] * p0[2] + p1[0] * p0[1] * p1[2] + p0[0] * p1[1] * p1[2]);
    f.a += w * p1[0] * p1[1] * p1[2];
  }
  f.d -= walk.isovalue;
  const double length = t1 - t0;
  const double s = first_root(f, walk.t_min - t0, length);
  if (s < 0.0) return false;
  const double t = t0 + s;
  if (!(t > walk.t_min && t < walk.t_max)) return false;
  walk.t = t;
  walk.cell = cell;
  walk.local = glm::clamp(a + s * d, glm::dvec3(0.0), glm::dvec3(1.0));
  return true;
}

glm::vec3 Isosurface::sample_gradient(int x, int y, int z) const {
  // Central differences, one-sided on the grid's faces.
  auto diff = [&](int axis) {
    glm::ivec3 p(x, y, z), m(x, y, z);
    p[axis] = std::min(p[axis] + 1, cells_[axis]);
    m[axis] = std::max(m[axis] - 1, 0);
    return (volume_.at(p.x, p.y, p.z) - volume_.at(m.x, m.y, m.z)) / float(p[axis] - m[axis]);
  };
  return {diff(0), diff(1), diff(2)};
}

glm::vec3 Isosurface::gradient_at(glm::ivec3 cell, glm::dvec3 local) const {
  const glm::vec3 f(local);
  glm::vec3 g(0.0f);
  for (int corner = 0; corner < 8; ++corner) {
    const int i = corner & 1, j = (corner >> 1) & 1, k = corner >> 2;
    g += sample_gradient(cell.x + i, cell.y + j, cell.z + k) * ((i ? f.x : 1 - f.x) * (j ? f.y : 1 - f.y) *
                                                                (k ? f.z : 1 - f.z));
  }
  return g;
}

namespace {

float isovalue_of(const Isosurface& self, const RTCIntersectContext* context) {
  const SceneState* state = TraceContext::of(context).state;
  const float chosen = state ? state->isovalues[self.index()] : NAN;
  return std::isnan(chosen) ? self.isovalue() : chosen;
}

void isosurface_intersect(const RTCIntersectFunctionNArguments* args) {
  const auto& self = *static_cast<const Isosurface*>(args->geometryUserPtr);
  const float isovalue = isovalue_of(self, args->context);
  embree::intersect_each(args, [&](glm::vec3 o, glm::vec3 d, float t_near, float t_far, embree::UserHit& hit) {
    IsosurfaceHit h;
    if (!self.intersect(o, d, t_near, t_far, isovalue, h)) return false;
    hit.t = h.t;
    hit.normal = h.normal;
    return true;
  });
}

void isosurface_occluded(const RTCOccludedFunctionNArguments* args) {
  const auto& self = *static_cast<const Isosurface*>(args->geometryUserPtr);
  const float isovalue = isovalue_of(self, args->context);
  embree::occluded_each(args, [&](glm::vec3 o, glm::vec3 d, float t_near, float t_far, embree::UserHit&) {
    IsosurfaceHit h;
    return self.intersect(o, d, t_near, t_far, isovalue, h);
  });
}

}  // namespace

RTCGeometry Isosurface::make_geometry(RTCDevice device) const {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
  rtcSetGeometryUserPrimitiveCount(g, 1);
  rtcSetGeometryUserData(g, const_cast<Isosurface*>(this));
  rtcSetGeometryBoundsFunction(
      g,
      [](const RTCBoundsFunctionArguments* args) {
        const auto& self = *static_cast<const Isosurface*>(args->geometryUserPtr);
        const Bounds b = self.bounds();
        const glm::vec3 pad(1e-5f * b.diagonal());
        *args->bounds_o = {b.lower.x - pad.x, b.lower.y - pad.y, b.lower.z - pad.z, 0.0f,
                           b.upper.x + pad.x, b.upper.y + pad.y, b.upper.z + pad.z, 0.0f};
      },
      nullptr);
  rtcSetGeometryIntersectFunction(g, isosurface_intersect);
  rtcSetGeometryOccludedFunction(g, isosurface_occluded);
  rtcCommitGeometry(g);
  return g;
}

}  // namespace frameless
