#pragma once
// Spline surfaces ray traced directly (section 3.3): an Embree user geometry whose primitives
// are rational Bezier patches. Each patch's parameter square is subdivided `depth` times; the
// boxes of the leaves come from the refined control nets and the boxes above them are their
// unions, built bottom up (tighter than boxes of the unrefined net). A ray walks a patch's
// hierarchy nearest box first and, in each leaf it enters, solves ray(t) = S(u, v) with
// Broyden's method from the middle of the leaf's interval. Leaves accept solutions a little
// outside their interval (they overlap), so no ray slips between two leaves. Scratch space is
// per thread (bezier_patch.h); nothing is locked.

#include <embree3/rtcore.h>

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "scene/bezier_patch.h"
#include "scene/scene.h"

namespace frameless {

// Counts of the calling thread's spline work, for tests and benchmarks.
struct SplineStats {
  uint64_t solves = 0;            // Broyden runs started (one per leaf entered)
  uint64_t iterations = 0;        // Broyden steps over all runs
  uint64_t converged = 0;         // runs that found a point of the surface on the ray
  uint64_t converged_iterations = 0;  // their steps
};
SplineStats& thread_spline_stats();

struct SplineHit {
  float t = 0.0f;
  float u = 0.0f, v = 0.0f;  // in the patch's [0, 1]^2
  glm::vec3 normal{0.0f};    // unnormalized, from the derivatives
};

class SplineSurfaces {
 public:
  SplineSurfaces(std::vector<BezierPatch> patches, int depth);

  size_t patch_count() const { return patches_.size(); }
  const BezierPatch& patch(size_t i) const { return patches_[i]; }
  const Bounds& patch_bounds(size_t i) const { return trees_[i].levels[0][0]; }
  int depth() const { return depth_; }

  // The nearest hit on patch i with t in (t_min, t_max).
  bool intersect(size_t patch, glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, SplineHit& hit) const;

  // An Embree user geometry over these patches (hit u, v: the surface's texture coordinates).
  // This object must outlive it.
  RTCGeometry make_geometry(RTCDevice device) const;

 private:
  struct Tree {
    std::vector<std::vector<Bounds>> levels;  // level k: 2^k x 2^k boxes, row by row
  };
  std::vector<BezierPatch> patches_;
  std::vector<Tree> trees_;
  std::vector<float> tolerance_;  // per patch: how close to the ray a solution must come
  int depth_;
};

}  // namespace frameless
