#include "formats/mesh_file.h"

#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include <assimp/Importer.hpp>
#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string_view>

#include "formats/guarded_io.h"
#include "util/check.h"
#include "util/input_file.h"
#include "util/isolated_call.h"
#include "util/user_error.h"

namespace frameless {

namespace {

constexpr std::string_view kMeshExtensions[] = {".obj", ".ply", ".stl", ".off", ".gltf", ".glb"};

}  // namespace

// In this process; load_mesh_file runs it in a child.
TriangleMesh load_mesh_file_here(const std::string& path, const std::string& scene_file, const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  // The file itself, checked here so that its problem is the message (not Assimp's guess).
  check_input_file(path, kMaxMeshFileBytes, where, "mesh file");
  // Assimp reads some forty formats; each is code that sees hostile bytes. Meshes come in these.
  if (!has_extension(path, kMeshExtensions))
    throw UserError(where, fmt::format("mesh file \"{}\": the mesh formats are .obj, .ply, .stl, .off, .gltf and .glb",
                                       path));
  std::error_code ec;
  std::filesystem::path folder = std::filesystem::weakly_canonical(std::filesystem::path(path), ec).parent_path();
  Assimp::Importer importer;
  auto* io = new GuardedIOSystem(folder);
  importer.SetIOHandler(io);  // the importer owns it
  // ValidateDataStructure runs first: out-of-range indices and the like are refused before
  // any other step (or our code) follows them.
  const aiScene* ai = importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate |
                                                  aiProcess_JoinIdenticalVertices | aiProcess_GenSmoothNormals |
                                                  aiProcess_PreTransformVertices | aiProcess_SortByPType);
  if (!ai || (ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !ai->mRootNode)
    throw UserError(where, fmt::format("cannot load mesh \"{}\": {}", path,
                                       !io->problem().empty() ? io->problem() : importer.GetErrorString()));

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
      if (std::abs(p.x) > 1e7f || std::abs(p.y) > 1e7f || std::abs(p.z) > 1e7f)
        throw UserError(where, fmt::format("mesh \"{}\": vertex {} of mesh {} lies beyond +-1e7", path, v, m));
      if (all_have_normals) {
        const aiVector3D& n = am->mNormals[v];
        mesh.normals.emplace_back(n.x, n.y, n.z);
      }
      if (all_have_uvs) mesh.uvs.emplace_back(am->mTextureCoords[0][v].x, am->mTextureCoords[0][v].y);
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3) continue;
      for (unsigned k = 0; k < 3; ++k)
        if (face.mIndices[k] >= am->mNumVertices)
          throw UserError(where, fmt::format("mesh \"{}\": face {} of mesh {} names vertex {} of {}", path, f, m,
                                             face.mIndices[k], am->mNumVertices));
      mesh.triangles.emplace_back(base + face.mIndices[0], base + face.mIndices[1], base + face.mIndices[2]);
    }
  }
  if (mesh.triangles.empty()) throw UserError(where, fmt::format("mesh \"{}\" holds no triangles", path));
  return mesh;
}

namespace {

template <class T>
void put(std::string& out, const std::vector<T>& v) {
  uint64_t n = v.size();
  out.append(reinterpret_cast<const char*>(&n), sizeof n);
  if (n) out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

template <class T>
void take(std::string_view& in, std::vector<T>& v) {
  uint64_t n = 0;
  FRAMELESS_CHECK(in.size() >= sizeof n);
  std::memcpy(&n, in.data(), sizeof n);
  in.remove_prefix(sizeof n);
  FRAMELESS_CHECK(n <= in.size() / sizeof(T));
  v.resize(n);
  if (n) std::memcpy(v.data(), in.data(), n * sizeof(T));
  in.remove_prefix(n * sizeof(T));
}

}  // namespace

TriangleMesh load_mesh_file(const std::string& path, const std::string& scene_file, const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  std::string bytes = call_isolated(
      [&] {
        TriangleMesh m = load_mesh_file_here(path, scene_file, json_path);
        std::string out;
        put(out, m.vertices), put(out, m.triangles), put(out, m.normals), put(out, m.uvs);
        return out;
      },
      where, fmt::format("mesh \"{}\"", path));
  TriangleMesh mesh;
  std::string_view in = bytes;
  take(in, mesh.vertices), take(in, mesh.triangles), take(in, mesh.normals), take(in, mesh.uvs);
  return mesh;
}

}  // namespace frameless
