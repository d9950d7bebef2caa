#pragma once
// A triangle mesh as the readers (formats/) and generators make it and SceneBuilder takes it.

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <vector>

namespace frameless {

struct TriangleMesh {
  std::vector<glm::vec3> vertices;
  std::vector<glm::uvec3> triangles;
  std::vector<glm::vec3> normals;  // per vertex, or empty
  std::vector<glm::vec2> uvs;      // per vertex texture coordinates, or empty
};

}  // namespace frameless
