#pragma once
// Triangle meshes from files through Assimp (OBJ, PLY, glTF and the rest it reads).

#include <string>

#include "scene/triangle_mesh.h"

namespace frameless {

// All triangles of every mesh in the file, with node transforms applied. Throws UserError
// (located at `json_path` of `scene_file`) when the file cannot be read or holds no triangles.
// Assimp runs in a child process (util/isolated_call.h): a file that crashes or hangs it is a
// UserError too.
TriangleMesh load_mesh_file(const std::string& path, const std::string& scene_file, const std::string& json_path);
// The same in this process (tests, and the child).
TriangleMesh load_mesh_file_here(const std::string& path, const std::string& scene_file, const std::string& json_path);

}  // namespace frameless
