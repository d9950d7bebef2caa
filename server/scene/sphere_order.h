#pragma once
// Spheres whose order means nothing (a sphere set of one material, from a file or generated) put
// in Morton order of their centres, so that every eight consecutive ones are near each other in
// space and SphereGroups can make them one BVH leaf: Embree then builds over an eighth as many
// boxes. The same spheres in any order give the same order (ties go by the old index).

#include <glm/vec4.hpp>
#include <vector>

namespace frameless {

void sort_along_morton_curve(std::vector<glm::vec4>& spheres);

}  // namespace frameless
