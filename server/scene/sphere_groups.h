#pragma once
// Spheres as an Embree user geometry whose primitive is a group of eight consecutive spheres
// rather than one: for sets whose every eight are neighbours in space (the crack stores each
// brick by 2x2x2 blocks). Embree's own spheres go through its hair builder (oriented boxes, no
// Morton variant), 5-7.6 s for a crack's 35 million; their 4.4 million groups build in 1.1-2.7 s,
// and a packet's rays test a group's spheres together, across the lanes (Embree stores a packet
// field by field, which is what vectorises), one ray all eight at once.
// A hit is the sphere's own: primID is the sphere's index in the set, Ng points out of it.

#include <embree3/rtcore.h>

#include <cstddef>
#include <glm/vec4.hpp>

namespace frameless {

class SphereGroups {
 public:
  static constexpr unsigned kGroupSize = 8;

  // Groups pay where their spheres fill their boxes: a ray that enters a group's box then meets
  // one of them. The crack's blocks fill a third of theirs (spheres of 0.45 of the spacing); a
  // million spheres of radius 0.004-0.012 strewn in a cube of 3 fill 0.025, and there Embree's
  // own spheres, each in its own box, trace 1.35x faster.
  static constexpr float kLeastFill = 0.2f;
  // The spheres' volume over their groups' boxes' (overlaps counted twice): whether to group.
  static float fill_of_boxes(const glm::vec4* spheres, size_t count);

  // Which build of the callbacks the geometry calls: AVX2 where the process's Embree ISA is (best),
  // or one of them (for tests: they give the same bits).
  enum class Kernels { best, avx2, baseline };

  // The spheres (centre, radius) are read in place; they must outlive the geometry.
  SphereGroups(const glm::vec4* spheres, size_t count, Kernels kernels = Kernels::best);

  // A committed user geometry over the groups, its user data this object.
  RTCGeometry make_geometry(RTCDevice device) const;

  // The callbacks make_geometry installs, for tests that call them as Embree would (with lanes
  // Embree's mask excludes poisoned): avx2 or baseline, as resolved for this object.
  struct Callbacks {
    RTCIntersectFunctionN intersect;
    RTCOccludedFunctionN occluded;
  };
  Callbacks callbacks() const;

  size_t group_count() const { return (count_ + kGroupSize - 1) / kGroupSize; }
  const glm::vec4* spheres() const { return spheres_; }
  size_t count() const { return count_; }

 private:
  const glm::vec4* spheres_;
  size_t count_;
  Kernels kernels_;
};

}  // namespace frameless
