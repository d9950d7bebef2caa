#pragma once
// Sets of many spheres (the paper's millions): read from a packed binary file or generated from
// a seed. The file format, little-endian:
//   8 bytes  magic "FLSPHR01"
//   8 bytes  uint64 count
//   count x  float32 x, y, z, radius
// Radii must be > 0, every number finite, and centres and radii within +-1e7 (as in scene files:
// beyond it float hit points lose the precision shading needs, and Embree's builder asserts).

#include <cstdint>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <string>
#include <vector>

#include "scene/scene_budget.h"

namespace frameless {

inline constexpr char kSphereSetMagic[8] = {'F', 'L', 'S', 'P', 'H', 'R', '0', '1'};
inline constexpr float kMaxSphereCoordinate = 1e7f;

// Throws UserError located at json_path of scene_file on any problem with the file; charges
// the spheres to the budget, when given, before allocating them.
std::vector<glm::vec4> read_sphere_set(const std::string& path, const std::string& scene_file,
                                       const std::string& json_path, SceneBudget* budget = nullptr);
// Throws UserError naming the path when the file cannot be written.
void write_sphere_set(const std::string& path, const std::vector<glm::vec4>& spheres);

struct SphereSetRecipe {
  uint64_t count = 1000;
  uint64_t seed = 1;
  glm::vec3 lower{-1.0f};
  glm::vec3 upper{1.0f};
  float min_radius = 0.01f;
  float max_radius = 0.02f;
};
// Uniformly placed centres and uniform radii; the same recipe gives the same spheres everywhere.
std::vector<glm::vec4> generate_sphere_set(const SphereSetRecipe& recipe);

}  // namespace frameless
