#pragma once
// A crack-propagation-style particle set (the paper's Figure 15, 35 million spheres from a
// material point method simulation): a block of material sampled as particles on a jittered
// lattice, cut by a planar crack whose faces open as the square root of the distance behind its
// front (the near-tip shape of linear elastic fracture), the front curved across the block.
// Each particle is coloured by the mode-I stress it would carry, K / sqrt(2 pi r) f(theta) with r
// its distance from the front in block heights, in log-spaced bins: one material per bin.
// Seeded: the same recipe gives the same spheres everywhere, on any number of cores.

#include <cstdint>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <vector>

namespace frameless {

struct CrackRecipe {
  uint64_t count = 100000;  // about this many particles (the nearest lattice to it)
  uint64_t seed = 1;
  glm::vec3 lower{-1.0f}, upper{1.0f};  // the block; the crack plane is y = its middle
  float opening = 0.06f;  // the crack's widest opening (at the block's face), in units of the block's height
  float tip = 0.55f;      // where the front is, as a fraction of the block along x
  int bins = 8;           // stress bins (materials), low to high
};

// Particles in brick order: bricks of 8^3 lattice points, x fastest, then y, then z, and within
// a brick by blocks of 2x2x2 points (x fastest, then y, then z, for the blocks and within each).
// So neighbours in space are near in memory along every axis, whatever their stress, and every
// eight spheres of a brick are one block (cut only at the lattice's edges): SphereGroups' leaves.
struct CrackSpheres {
  // A run of brick layers, filled in place by one thread: its spheres (centre, radius) and each
  // one's stress bin, 0 (low) to bins - 1.
  struct Run {
    std::vector<glm::vec4> spheres;
    std::vector<uint8_t> bins;
  };
  static constexpr int kMaxBins = 256;
  static constexpr int kMaxRuns = 8;  // the runs do not depend on the cores that made them
  std::vector<Run> runs;
  glm::ivec3 lattice{0};  // particles per axis; the crack moves particles, it removes none
  float spacing = 0.0f;   // between lattice points
  uint64_t count() const;
};

// The lattice nearest to `count` equally spaced points in the block: its points per axis.
glm::ivec3 crack_lattice(const CrackRecipe& recipe);
// On `threads` cores (0: all of them, at most kMaxRuns); the spheres are the same on any.
CrackSpheres generate_crack_spheres(const CrackRecipe& recipe, int threads = 0);

// The crack front's x at depth z, and the half-opening of the crack at (x, z) (0 ahead of the
// front), for tests.
float crack_front_x(const CrackRecipe& recipe, float z);
float crack_half_opening(const CrackRecipe& recipe, float x, float z);

}  // namespace frameless
