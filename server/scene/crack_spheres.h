#pragma once
// A crack-propagation-style particle set (the paper's Figure 15, 35 million spheres from a
// material point method simulation): a block of material sampled as particles on a jittered
// lattice, cut by a planar crack whose faces open as the square root of the distance behind its
// front (the near-tip shape of linear elastic fracture), the front curved across the block.
// Each particle is coloured by the mode-I stress it would carry, K / sqrt(2 pi r) f(theta) with r
// its distance from the front in block heights, in log-spaced bins: one sphere group per bin,
// each with its own material. Seeded: the same recipe gives the same spheres everywhere.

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

struct CrackSpheres {
  std::vector<std::vector<glm::vec4>> bins;  // spheres (centre, radius) by stress bin, low to high
  glm::ivec3 lattice{0};                     // particles per axis before the crack removed none
  float spacing = 0.0f;                      // between lattice points
  uint64_t count() const;
};

// The lattice nearest to `count` equally spaced points in the block: its points per axis.
glm::ivec3 crack_lattice(const CrackRecipe& recipe);
CrackSpheres generate_crack_spheres(const CrackRecipe& recipe);

// The crack front's x at depth z, and the half-opening of the crack at (x, z) (0 ahead of the
// front), for tests.
float crack_front_x(const CrackRecipe& recipe, float z);
float crack_half_opening(const CrackRecipe& recipe, float x, float z);

}  // namespace frameless
