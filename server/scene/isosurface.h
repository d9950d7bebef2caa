#pragma once
// Isosurfaces of a scalar volume ray traced directly (Parker et al., "Interactive ray tracing
// for isosurface rendering", 1998, the paper's reference [23]): no triangles are extracted, so
// the isovalue can change from one ray to the next (each View carries its own, SceneState).
//
// Space is skipped with a hierarchy of macrocells: level 1 groups 4^3 cells and keeps the
// smallest and largest sample under them, each level above groups 4^3 of the one below. A ray
// walks the top level front to back (a 3D DDA) and descends only into macrocells whose
// [min, max] holds the isovalue; in a cell it finds the first root of the trilinear
// interpolant along the ray, a cubic in t, exactly (the cubic's extrema split it into monotone
// pieces, the first piece that changes sign is refined by safeguarded regula falsi, in double).
// Normals are the gradient of central differences, trilinearly interpolated (smooth across
// cells, unlike the interpolant's own gradient).

#include <embree3/rtcore.h>

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <vector>

#include "scene/scalar_volume.h"
#include "scene/scene.h"

namespace frameless {

// Counts of the calling thread's isosurface work, for tests and benchmarks.
struct IsosurfaceStats {
  uint64_t rays = 0;
  uint64_t cells_solved = 0;  // cells whose cubic was set up (their corners straddle the isovalue)
  uint64_t cells_visited = 0; // level-0 cells the walk reached
};
IsosurfaceStats& thread_isosurface_stats();

struct IsosurfaceHit {
  float t = 0.0f;
  glm::vec3 normal{0.0f};  // unit, toward the outside (see Isosurface::Inside)
};

class Isosurface {
 public:
  // Which side of the isovalue is the object's inside, where normals point away from.
  enum class Inside { above, below };
  // The walk: the macrocell hierarchy, or every cell the ray crosses (for tests and benchmarks).
  enum class Traversal { macrocells, every_cell };

  // The volume fills the box [lower, upper]; `isovalue` is the one rays see unless their
  // SceneState names another; `index` is the volume's place in the scene (SceneState).
  Isosurface(ScalarVolume volume, glm::vec3 lower, glm::vec3 upper, float isovalue, Inside inside, size_t index);

  const ScalarVolume& volume() const { return volume_; }
  glm::vec2 range() const { return range_; }
  float isovalue() const { return isovalue_; }
  size_t index() const { return index_; }
  Bounds bounds() const;
  int levels() const { return int(levels_.size()); }  // macrocell levels above the cells

  // The nearest point with t in (t_min, t_max) where the interpolant equals `isovalue`.
  bool intersect(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, float isovalue, IsosurfaceHit& hit,
                 Traversal traversal = Traversal::macrocells) const;
  // The interpolated value at a world point inside the box (tests).
  float value_at(glm::vec3 world) const;

  // An Embree user geometry of one primitive, the volume's box. It reads each ray's isovalue
  // from its TraceContext. This object must outlive it.
  RTCGeometry make_geometry(RTCDevice device) const;

 private:
  struct Level {
    glm::ivec3 size{0};             // macrocells per axis
    std::vector<glm::vec2> bounds;  // min and max sample under each, x fastest
  };
  struct Walk;
  bool march(Walk& walk, int level, glm::ivec3 lo, glm::ivec3 hi, double t0, double t1) const;
  bool solve_cell(Walk& walk, glm::ivec3 cell, double t0, double t1) const;
  glm::vec3 gradient_at(glm::ivec3 cell, glm::dvec3 local) const;
  glm::vec3 sample_gradient(int x, int y, int z) const;

  ScalarVolume volume_;
  glm::vec3 lower_, upper_;
  glm::vec3 to_index_;  // cells per world unit along each axis
  float isovalue_;
  Inside inside_;
  size_t index_;
  glm::vec2 range_;
  glm::ivec3 cells_;
  std::vector<Level> levels_;  // levels_[k] groups 4^(k+1) cells per axis
};

}  // namespace frameless
