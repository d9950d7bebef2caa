#pragma once
// Large sets of spheres as an Embree user geometry whose primitive is a group of consecutive
// spheres (kGroupSize of them) rather than one sphere: Embree's own points go through its hair
// builder (oriented boxes, no Morton variant), which takes 5-7 s for a crack's 35 million; a
// group of neighbours (the crack stores them in brick order) is one box to the builder, so it
// sorts an eighth as many boxes, and the rays test a group's spheres together, across the rays
// of a packet (the packet is stored lane by lane, which is what vectorises).
// The hit is the sphere's own: primID is the sphere's index in the set, Ng points out of it.

#include <embree3/rtcore.h>

#include <cstddef>
#include <glm/vec4.hpp>

namespace frameless {

class SphereGroups {
 public:
  static constexpr unsigned kGroupSize = 8;

  // The spheres (centre, radius) are read in place; they must outlive the geometry.
  SphereGroups(const glm::vec4* spheres, size_t count) : spheres_(spheres), count_(count) {}

  // A committed user geometry over the groups, its user data this object.
  RTCGeometry make_geometry(RTCDevice device) const;

  size_t group_count() const { return (count_ + kGroupSize - 1) / kGroupSize; }
  const glm::vec4* spheres() const { return spheres_; }
  size_t count() const { return count_; }

 private:
  const glm::vec4* spheres_;
  size_t count_;
};

}  // namespace frameless
