#include "formats/model_file.h"

#include <assimp/GltfMaterial.h>
#include <assimp/ObjMaterial.h>
#include <assimp/material.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <fmt/format.h>

#include <algorithm>
#include <assimp/Importer.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/trigonometric.hpp>
#include <nlohmann/json.hpp>
#include <array>
#include <unordered_map>

#include "formats/guarded_io.h"
#include "util/input_file.h"
#include "util/isolated_call.h"
#include "util/user_error.h"

namespace frameless {

namespace {

constexpr std::string_view kModelExtensions[] = {".gltf", ".glb", ".obj", ".ply", ".stl", ".off"};
// A hostile scene graph can instance one mesh a million times: the triangles all its instances
// make are bounded here, before the scene budget (which charges them) is even asked.
constexpr size_t kMaxModelTriangles = size_t(64) << 20;
constexpr size_t kMaxNodes = 1 << 20;

glm::mat4 to_glm(const aiMatrix4x4& m) {
  // Assimp's matrices are row-major, GLM's column-major.
  return glm::transpose(glm::make_mat4(&m.a1));
}

glm::vec3 to_glm(const aiColor3D& c) { return {c.r, c.g, c.b}; }
glm::vec3 to_glm(const aiVector3D& v) { return {v.x, v.y, v.z}; }

bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

shading::Wrap wrap_of(int mode) {
  switch (mode) {
    case aiTextureMapMode_Clamp: return shading::Wrap::clamp;
    case aiTextureMapMode_Mirror: return shading::Wrap::mirror;
    default: return shading::Wrap::repeat;
  }
}

// The authored properties of one Assimp material, and its base-colour texture (added to
// `model.textures` once per name).
AuthoredMaterial read_material(const aiScene& ai, const aiMaterial& am, bool gltf, const std::filesystem::path& folder,
                               Model& model, std::unordered_map<std::string, int>& texture_ids) {
  AuthoredMaterial m;
  m.gltf = gltf;
  aiString name;
  if (am.Get(AI_MATKEY_NAME, name) == AI_SUCCESS) m.name = name.C_Str();
  aiColor4D base;
  aiColor3D c;
  if (am.Get(AI_MATKEY_BASE_COLOR, base) == AI_SUCCESS) {
    m.diffuse = {base.r, base.g, base.b};
    m.opacity = base.a;
  } else if (am.Get(AI_MATKEY_COLOR_DIFFUSE, c) == AI_SUCCESS) {
    m.diffuse = to_glm(c);
  }
  float f = 0.0f;
  if (!gltf && am.Get(AI_MATKEY_OPACITY, f) == AI_SUCCESS) m.opacity = f;
  if (am.Get(AI_MATKEY_COLOR_SPECULAR, c) == AI_SUCCESS) m.specular = to_glm(c);
  if (am.Get(AI_MATKEY_SHININESS, f) == AI_SUCCESS) m.shininess = f;
  if (am.Get(AI_MATKEY_REFRACTI, f) == AI_SUCCESS) m.ior = f;
  int illum = 0;
  if (am.Get(AI_MATKEY_OBJ_ILLUM, illum) == AI_SUCCESS) m.illum = illum;
  if (am.Get(AI_MATKEY_COLOR_EMISSIVE, c) == AI_SUCCESS) m.emission = to_glm(c);
  if (am.Get(AI_MATKEY_EMISSIVE_INTENSITY, f) == AI_SUCCESS) m.emission *= f;
  if (am.Get(AI_MATKEY_METALLIC_FACTOR, f) == AI_SUCCESS) m.metallic = f;
  if (am.Get(AI_MATKEY_ROUGHNESS_FACTOR, f) == AI_SUCCESS) m.roughness = f;
  if (am.Get(AI_MATKEY_TRANSMISSION_FACTOR, f) == AI_SUCCESS) m.transmission = f;
  aiString mode;
  if (am.Get(AI_MATKEY_GLTF_ALPHAMODE, mode) == AI_SUCCESS) m.alpha_mode = mode.C_Str();
  if (am.Get(AI_MATKEY_GLTF_ALPHACUTOFF, f) == AI_SUCCESS) m.alpha_cutoff = f;
  // Non-finite numbers are the file's error, not ours to shade with.
  for (float* v : {&m.opacity, &m.shininess, &m.ior, &m.metallic, &m.roughness, &m.transmission, &m.alpha_cutoff})
    if (!std::isfinite(*v)) *v = 0.0f;
  for (glm::vec3* v : {&m.diffuse, &m.specular, &m.emission})
    if (!finite(*v)) *v = glm::vec3(0.0f);

  for (aiTextureType type : {aiTextureType_BASE_COLOR, aiTextureType_DIFFUSE}) {
    aiString path;
    if (am.GetTextureCount(type) == 0 || am.GetTexture(type, 0, &path) != AI_SUCCESS) continue;
    const std::string texture_name = path.C_Str();
    if (auto it = texture_ids.find(texture_name); it != texture_ids.end()) {
      m.texture = it->second;
      break;
    }
    ModelTexture t;
    t.name = texture_name;
    int u = aiTextureMapMode_Wrap, v = aiTextureMapMode_Wrap;
    am.Get(AI_MATKEY_MAPPINGMODE_U(type, 0), u);
    am.Get(AI_MATKEY_MAPPINGMODE_V(type, 0), v);
    t.wrap_u = wrap_of(u), t.wrap_v = wrap_of(v);
    if (const aiTexture* embedded = ai.GetEmbeddedTexture(texture_name.c_str())) {
      if (embedded->mHeight != 0) {
        model.warnings.push_back(fmt::format("material \"{}\": texture \"{}\" is embedded as raw texels, which are not "
                                             "read: its flat colour instead", m.name, texture_name));
        break;
      }
      t.bytes.assign(reinterpret_cast<const char*>(embedded->pcData), embedded->mWidth);
      t.format = std::string(embedded->achFormatHint, strnlen(embedded->achFormatHint, sizeof embedded->achFormatHint));
    } else {
      std::string relative = texture_name;
      std::replace(relative.begin(), relative.end(), '\\', '/');
      // Only files within the model's own folder: a model from someone else must not show a
      // client the server's other files as its texture.
      std::error_code ec;
      const std::filesystem::path file = std::filesystem::weakly_canonical(folder / relative, ec);
      const std::filesystem::path inside = file.lexically_relative(folder);
      if (ec || std::filesystem::path(relative).is_absolute() || inside.empty() || *inside.begin() == "..") {
        model.warnings.push_back(fmt::format("material \"{}\": texture \"{}\" lies outside the model's folder: its "
                                             "flat colour instead", m.name, texture_name));
        break;
      }
      t.file = file.string();
    }
    texture_ids[texture_name] = int(model.textures.size());
    m.texture = int(model.textures.size());
    model.textures.push_back(std::move(t));
    break;
  }
  return m;
}

CameraSpec camera_of(const aiCamera& cam, const glm::mat4& to_world, bool gltf) {
  CameraSpec spec;
  const float aspect = cam.mAspect > 0.0f ? cam.mAspect : 1.0f;
  if (gltf) {
    // glTF's camera is its node's: at the origin looking down -z, +y up. Assimp 5.2's glTF reader
    // also copies the node's translation into mPosition (the node keeps it too) and stores
    // yfov times the aspect ratio as mHorizontalFOV (both seen with the file in model_file_test).
    spec.eye = glm::vec3(to_world * glm::vec4(0.0f, 0.0f, 0.0f, 1.0f));
    spec.look_at = glm::vec3(to_world * glm::vec4(0.0f, 0.0f, -1.0f, 1.0f));
    spec.up = glm::vec3(to_world * glm::vec4(0.0f, 1.0f, 0.0f, 0.0f));
    spec.fov_degrees = glm::degrees(cam.mHorizontalFOV / aspect);
  } else {
    // Elsewhere aiCamera's documented meaning: its frame in its node's, half the horizontal angle.
    const glm::vec3 position = to_glm(cam.mPosition);
    spec.eye = glm::vec3(to_world * glm::vec4(position, 1.0f));
    spec.look_at = glm::vec3(to_world * glm::vec4(position + to_glm(cam.mLookAt), 1.0f));
    spec.up = glm::vec3(to_world * glm::vec4(to_glm(cam.mUp), 0.0f));
    spec.fov_degrees = glm::degrees(2.0f * std::atan(std::tan(cam.mHorizontalFOV) / aspect));
  }
  if (glm::length(spec.up) > 0.0f) spec.up = glm::normalize(spec.up);
  return spec;
}

}  // namespace

bool is_model_file(const std::string& path) { return has_extension(path, kModelExtensions); }

size_t Model::triangle_count() const {
  size_t n = 0;
  for (const ModelPart& p : parts) n += p.mesh.triangles.size();
  return n;
}

Model load_model_file_here(const std::string& path, const std::string& scene_file, const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  check_input_file(path, kMaxMeshFileBytes, where, "model file");
  if (!is_model_file(path))
    throw UserError(where, fmt::format("model \"{}\": the model formats are .gltf, .glb, .obj, .ply, .stl and .off", path));
  const bool gltf = has_extension(path, std::array<std::string_view, 2>{".gltf", ".glb"});
  std::error_code ec;
  const std::filesystem::path folder =
      std::filesystem::weakly_canonical(std::filesystem::path(path), ec).parent_path();
  Assimp::Importer importer;
  auto* io = new GuardedIOSystem(folder);
  importer.SetIOHandler(io);  // the importer owns it
  // The scene graph stays (no PreTransformVertices): instances and cameras need their nodes.
  // Normals are the file's; a file without them is shaded flat, as glTF asks.
  // glTF is indexed already: joining identical vertices would only hash them all (a third of
  // the load of a million-triangle GLB). OBJ and the others come a corner at a time.
  const unsigned join = gltf ? 0u : unsigned(aiProcess_JoinIdenticalVertices);
  const aiScene* ai =
      importer.ReadFile(path, aiProcess_ValidateDataStructure | aiProcess_Triangulate | join | aiProcess_SortByPType);
  // A file Assimp read whole but without a mesh (a camera alone) it calls incomplete.
  if (ai && ai->mRootNode && ai->mNumMeshes == 0 && io->problem().empty())
    throw UserError(where, fmt::format("model \"{}\" holds no triangles", path));
  if (!ai || (ai->mFlags & AI_SCENE_FLAGS_INCOMPLETE) || !ai->mRootNode)
    throw UserError(where, fmt::format("cannot load model \"{}\": {}", path,
                                       !io->problem().empty() ? io->problem() : importer.GetErrorString()));

  Model model;
  std::unordered_map<std::string, int> texture_ids;
  for (unsigned i = 0; i < ai->mNumMaterials; ++i)
    model.materials.push_back(read_material(*ai, *ai->mMaterials[i], gltf, folder, model, texture_ids));
  if (model.materials.empty()) model.materials.push_back({.name = "default"});

  // The nodes, depth first, each with its transform to the world.
  struct Visit {
    const aiNode* node;
    glm::mat4 to_world;
  };
  std::vector<Visit> stack{{ai->mRootNode, to_glm(ai->mRootNode->mTransformation)}};
  std::unordered_map<std::string, glm::mat4> node_to_world;
  size_t visited = 0, triangles = 0;
  while (!stack.empty()) {
    const Visit v = stack.back();
    stack.pop_back();
    if (++visited > kMaxNodes)
      throw UserError(where, fmt::format("model \"{}\" has more than {} node instances", path, kMaxNodes));
    node_to_world.emplace(v.node->mName.C_Str(), v.to_world);
    const glm::mat3 normal_to_world = glm::inverseTranspose(glm::mat3(v.to_world));
    const bool mirrored = glm::determinant(glm::mat3(v.to_world)) < 0.0f;
    for (unsigned k = 0; k < v.node->mNumMeshes; ++k) {
      const unsigned index = v.node->mMeshes[k];
      if (index >= ai->mNumMeshes) continue;
      const aiMesh& am = *ai->mMeshes[index];
      if (!(am.mPrimitiveTypes & aiPrimitiveType_TRIANGLE)) continue;
      ModelPart part;
      part.node = v.node->mName.C_Str();
      part.material = am.mMaterialIndex < model.materials.size() ? am.mMaterialIndex : 0;
      TriangleMesh& mesh = part.mesh;
      mesh.vertices.reserve(am.mNumVertices);
      for (unsigned i = 0; i < am.mNumVertices; ++i) {
        const glm::vec3 p = glm::vec3(v.to_world * glm::vec4(to_glm(am.mVertices[i]), 1.0f));
        if (!finite(p))
          throw UserError(where, fmt::format("model \"{}\" has a non-finite vertex ({} of mesh {})", path, i, index));
        if (std::abs(p.x) > 1e7f || std::abs(p.y) > 1e7f || std::abs(p.z) > 1e7f)
          throw UserError(where, fmt::format("model \"{}\": vertex {} of mesh {} lies beyond +-1e7", path, i, index));
        mesh.vertices.push_back(p);
      }
      if (am.HasNormals()) {
        mesh.normals.reserve(am.mNumVertices);
        for (unsigned i = 0; i < am.mNumVertices; ++i) {
          glm::vec3 n = normal_to_world * to_glm(am.mNormals[i]);
          const float length = glm::length(n);
          mesh.normals.push_back(length > 0.0f && std::isfinite(length) ? n / length : glm::vec3(0.0f, 0.0f, 1.0f));
        }
      }
      if (am.HasTextureCoords(0)) {
        mesh.uvs.reserve(am.mNumVertices);
        for (unsigned i = 0; i < am.mNumVertices; ++i) {
          glm::vec2 uv(am.mTextureCoords[0][i].x, am.mTextureCoords[0][i].y);
          mesh.uvs.push_back(std::isfinite(uv.x) && std::isfinite(uv.y) ? uv : glm::vec2(0.0f));
        }
      }
      for (unsigned f = 0; f < am.mNumFaces; ++f) {
        const aiFace& face = am.mFaces[f];
        if (face.mNumIndices != 3) continue;
        for (unsigned c = 0; c < 3; ++c)
          if (face.mIndices[c] >= am.mNumVertices)
            throw UserError(where, fmt::format("model \"{}\": face {} of mesh {} names vertex {} of {}", path, f, index,
                                               face.mIndices[c], am.mNumVertices));
        // A mirroring transform turns the winding: keep the outward side outward.
        if (mirrored)
          mesh.triangles.emplace_back(face.mIndices[0], face.mIndices[2], face.mIndices[1]);
        else
          mesh.triangles.emplace_back(face.mIndices[0], face.mIndices[1], face.mIndices[2]);
      }
      triangles += mesh.triangles.size();
      if (triangles > kMaxModelTriangles)
        throw UserError(where, fmt::format("model \"{}\" makes more than {} triangles with its instances", path,
                                           kMaxModelTriangles));
      if (!mesh.triangles.empty()) model.parts.push_back(std::move(part));
    }
    for (unsigned c = 0; c < v.node->mNumChildren; ++c)
      if (const aiNode* child = v.node->mChildren[c])
        stack.push_back({child, v.to_world * to_glm(child->mTransformation)});
  }
  if (model.parts.empty()) throw UserError(where, fmt::format("model \"{}\" holds no triangles", path));

  auto world_of = [&](const aiString& name) {
    auto it = node_to_world.find(name.C_Str());
    return it != node_to_world.end() ? it->second : glm::mat4(1.0f);
  };
  for (unsigned i = 0; i < ai->mNumCameras; ++i) {
    const aiCamera& cam = *ai->mCameras[i];
    ModelCamera c{cam.mName.C_Str(), camera_of(cam, world_of(cam.mName), gltf)};
    if (c.name.empty()) c.name = fmt::format("camera {}", i);
    if (auto problem = find_camera_problem(c.spec)) {
      model.warnings.push_back(fmt::format("camera \"{}\" is degenerate ({}: {}): left out", c.name, problem->field,
                                           problem->problem));
      continue;
    }
    model.cameras.push_back(std::move(c));
  }
  for (unsigned i = 0; i < ai->mNumLights; ++i) {
    const aiLight& light = *ai->mLights[i];
    const glm::mat4 to_world = world_of(light.mName);
    ModelLight l;
    l.name = light.mName.C_Str();
    l.position = glm::vec3(to_world * glm::vec4(to_glm(light.mPosition), 1.0f));
    l.direction = glm::vec3(to_world * glm::vec4(to_glm(light.mDirection), 0.0f));
    l.color = to_glm(light.mColorDiffuse);
    switch (light.mType) {
      case aiLightSource_POINT: l.kind = ModelLight::Kind::point; break;
      case aiLightSource_SPOT: l.kind = ModelLight::Kind::spot; break;
      case aiLightSource_DIRECTIONAL: l.kind = ModelLight::Kind::directional; break;
      default:
        model.warnings.push_back(fmt::format("light \"{}\" is of a kind not read (only point, spot and directional)",
                                             l.name));
        continue;
    }
    const float length = glm::length(l.direction);
    if (l.kind != ModelLight::Kind::point && !(length > 0.0f && std::isfinite(length))) {
      model.warnings.push_back(fmt::format("light \"{}\" has no direction: left out", l.name));
      continue;
    }
    if (l.kind != ModelLight::Kind::point) l.direction /= length;
    if (!finite(l.position) || !finite(l.color)) {
      model.warnings.push_back(fmt::format("light \"{}\" has non-finite values: left out", l.name));
      continue;
    }
    model.lights.push_back(l);
  }
  return model;
}

namespace {

// The model across the child's pipe: its description as CBOR, then every array's bytes raw
// (the JSON holds their byte counts; CBOR's byte-at-a-time binary reader took a fifth of a
// million-triangle model's load), and the same for embedded textures.
struct Blobs {
  std::string bytes;
  size_t read = 0;
  template <class T>
  size_t put(const std::vector<T>& v) {
    bytes.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
    return v.size() * sizeof(T);
  }
  size_t put(const std::string& s) {
    bytes += s;
    return s.size();
  }
  template <class T>
  std::vector<T> take(const nlohmann::json& length) {
    const size_t n = length.get<size_t>();
    if (n % sizeof(T) != 0 || n > bytes.size() - read) throw std::runtime_error("a blob past the end");
    std::vector<T> v(n / sizeof(T));
    if (n) std::memcpy(v.data(), bytes.data() + read, n);
    read += n;
    return v;
  }
  std::string take_string(const nlohmann::json& length) {
    const size_t n = length.get<size_t>();
    if (n > bytes.size() - read) throw std::runtime_error("a blob past the end");
    std::string s = bytes.substr(read, n);
    read += n;
    return s;
  }
};

nlohmann::json vec(glm::vec3 v) { return {v.x, v.y, v.z}; }
glm::vec3 vec(const nlohmann::json& j) { return {j.at(0).get<float>(), j.at(1).get<float>(), j.at(2).get<float>()}; }

std::string to_bytes(const Model& model) {
  nlohmann::json j;
  Blobs blobs;
  for (const ModelPart& p : model.parts)
    j["parts"].push_back({{"material", p.material},
                          {"node", p.node},
                          {"vertices", blobs.put(p.mesh.vertices)},
                          {"triangles", blobs.put(p.mesh.triangles)},
                          {"normals", blobs.put(p.mesh.normals)},
                          {"uvs", blobs.put(p.mesh.uvs)}});
  for (const AuthoredMaterial& m : model.materials)
    j["materials"].push_back({{"name", m.name},
                              {"gltf", m.gltf},
                              {"diffuse", vec(m.diffuse)},
                              {"opacity", m.opacity},
                              {"specular", vec(m.specular)},
                              {"shininess", m.shininess},
                              {"ior", m.ior},
                              {"illum", m.illum},
                              {"emission", vec(m.emission)},
                              {"metallic", m.metallic},
                              {"roughness", m.roughness},
                              {"transmission", m.transmission},
                              {"alpha_mode", m.alpha_mode},
                              {"alpha_cutoff", m.alpha_cutoff},
                              {"texture", m.texture}});
  for (const ModelTexture& t : model.textures)
    j["textures"].push_back({{"name", t.name},
                             {"file", t.file},
                             {"bytes", blobs.put(t.bytes)},
                             {"format", t.format},
                             {"wrap", {int(t.wrap_u), int(t.wrap_v)}}});
  for (const ModelCamera& c : model.cameras)
    j["cameras"].push_back({{"name", c.name},
                            {"eye", vec(c.spec.eye)},
                            {"look_at", vec(c.spec.look_at)},
                            {"up", vec(c.spec.up)},
                            {"fov", c.spec.fov_degrees}});
  for (const ModelLight& l : model.lights)
    j["lights"].push_back({{"name", l.name},
                           {"kind", int(l.kind)},
                           {"position", vec(l.position)},
                           {"direction", vec(l.direction)},
                           {"color", vec(l.color)}});
  j["warnings"] = model.warnings;
  std::vector<uint8_t> cbor = nlohmann::json::to_cbor(j);
  std::string out(8, '\0');
  const uint64_t length = cbor.size();
  std::memcpy(out.data(), &length, 8);
  out.append(cbor.begin(), cbor.end());
  return out + blobs.bytes;
}

Model from_bytes(const std::string& bytes) {
  uint64_t length = 0;
  if (bytes.size() < 8) throw std::runtime_error("a model message without its length");
  std::memcpy(&length, bytes.data(), 8);
  if (length > bytes.size() - 8) throw std::runtime_error("a model message shorter than it says");
  const nlohmann::json j = nlohmann::json::from_cbor(bytes.begin() + 8, bytes.begin() + 8 + std::ptrdiff_t(length));
  Blobs blobs{bytes.substr(8 + length)};
  Model model;
  auto each = [&](const char* key, auto&& f) {
    if (j.contains(key))
      for (const nlohmann::json& e : j.at(key)) f(e);
  };
  each("parts", [&](const nlohmann::json& e) {
    ModelPart p;
    p.material = e.at("material").get<uint32_t>();
    p.node = e.at("node").get<std::string>();
    p.mesh.vertices = blobs.take<glm::vec3>(e.at("vertices"));
    p.mesh.triangles = blobs.take<glm::uvec3>(e.at("triangles"));
    p.mesh.normals = blobs.take<glm::vec3>(e.at("normals"));
    p.mesh.uvs = blobs.take<glm::vec2>(e.at("uvs"));
    model.parts.push_back(std::move(p));
  });
  each("materials", [&](const nlohmann::json& e) {
    AuthoredMaterial m;
    m.name = e.at("name").get<std::string>();
    m.gltf = e.at("gltf").get<bool>();
    m.diffuse = vec(e.at("diffuse"));
    m.opacity = e.at("opacity").get<float>();
    m.specular = vec(e.at("specular"));
    m.shininess = e.at("shininess").get<float>();
    m.ior = e.at("ior").get<float>();
    m.illum = e.at("illum").get<int>();
    m.emission = vec(e.at("emission"));
    m.metallic = e.at("metallic").get<float>();
    m.roughness = e.at("roughness").get<float>();
    m.transmission = e.at("transmission").get<float>();
    m.alpha_mode = e.at("alpha_mode").get<std::string>();
    m.alpha_cutoff = e.at("alpha_cutoff").get<float>();
    m.texture = e.at("texture").get<int>();
    model.materials.push_back(std::move(m));
  });
  each("textures", [&](const nlohmann::json& e) {
    ModelTexture t;
    t.name = e.at("name").get<std::string>();
    t.file = e.at("file").get<std::string>();
    t.bytes = blobs.take_string(e.at("bytes"));
    t.format = e.at("format").get<std::string>();
    t.wrap_u = shading::Wrap(e.at("wrap").at(0).get<int>());
    t.wrap_v = shading::Wrap(e.at("wrap").at(1).get<int>());
    model.textures.push_back(std::move(t));
  });
  each("cameras", [&](const nlohmann::json& e) {
    model.cameras.push_back({e.at("name").get<std::string>(),
                             CameraSpec{.eye = vec(e.at("eye")), .look_at = vec(e.at("look_at")), .up = vec(e.at("up")),
                                        .fov_degrees = e.at("fov").get<float>()}});
  });
  each("lights", [&](const nlohmann::json& e) {
    model.lights.push_back({ModelLight::Kind(e.at("kind").get<int>()), e.at("name").get<std::string>(),
                            vec(e.at("position")), vec(e.at("direction")), vec(e.at("color"))});
  });
  model.warnings = j.at("warnings").get<std::vector<std::string>>();
  return model;
}

}  // namespace

Model load_model_file(const std::string& path, const std::string& scene_file, const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  const std::string bytes = call_isolated(
      [&] { return to_bytes(load_model_file_here(path, scene_file, json_path)); }, where,
      fmt::format("model \"{}\"", path));
  return from_bytes(bytes);
}

}  // namespace frameless
