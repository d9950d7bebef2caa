#include "scene/mesh_file.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include <assimp/Importer.hpp>
#include <cmath>
#include <filesystem>

#include "util/user_error.h"

namespace frameless {

TriangleMesh load_mesh_file(const std::string& path, const std::string& scene_file, const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw UserError(where, fmt::format("mesh file \"{}\" does not exist or is not a file", path));
  Assimp::Importer importer;
  const aiScene* ai = importer.ReadFile(path, aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                                  aiProcess_GenSmoothNormals | aiProcess_PreTransformVertices |
                                                  aiProcess_SortByPType);
  if (!ai || (ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !ai->mRootNode)
    throw UserError(where, fmt::format("cannot load mesh \"{}\": {}", path, importer.GetErrorString()));

  TriangleMesh mesh;
  bool all_have_normals = true;
  bool all_have_uvs = true;
  for (unsigned m = 0; m < ai->mNumMeshes; ++m) {
    all_have_normals &= ai->mMeshes[m]->HasNormals();
    all_have_uvs &= ai->mMeshes[m]->HasTextureCoords(0);
  }
  for (unsigned m = 0; m < ai->mNumMeshes; ++m) {
    const aiMesh* am = ai->mMeshes[m];
    if (!(am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
    uint32_t base = uint32_t(mesh.vertices.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z))
        throw UserError(where, fmt::format("mesh \"{}\" has a non-finite vertex ({} of mesh {})", path, v, m));
      mesh.vertices.emplace_back(p.x, p.y, p.z);
      if (all_have_normals) {
        const aiVector3D& n = am->mNormals[v];
        mesh.normals.emplace_back(n.x, n.y, n.z);
      }
      if (all_have_uvs) mesh.uvs.emplace_back(am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      mesh.triangles.emplace_back(base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]);
    }
  }
  if (mesh.triangles.empty()) throw UserError(where, fmt::format("mesh \"{}\" holds no triangles", path));
  return mesh;
}

}  // namespace frameless
