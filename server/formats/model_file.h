#pragma once
// A user's model as its author made it (glTF 2.0 / GLB, OBJ with MTL, and the other formats of
// formats/mesh_file.h), through Assimp: the scene graph's meshes with their node transforms,
// each primitive with its own material, per-vertex normals and texture coordinates where the
// file has them; the materials' authored properties (formats/model_materials.h maps them onto
// the renderer's); textures (files beside the model, or embedded in a
// GLB); cameras; and punctual lights (KHR_lights_punctual, and what else Assimp reads).
//
// Assimp runs in a child process (util/isolated_call.h), as for plain meshes: a file that
// crashes or hangs it is a UserError, never the server's end.

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "scene/camera.h"
#include "scene/triangle_mesh.h"
#include "shading/material.h"
#include "shading/texture.h"

namespace frameless {

// A material's properties as the file gives them (absent ones keep these defaults).
struct AuthoredMaterial {
  std::string name;
  bool gltf = false;              // from glTF (metallic-roughness), else OBJ/MTL-like
  glm::vec3 diffuse{0.8f};        // MTL Kd; glTF baseColorFactor's RGB
  float opacity = 1.0f;           // MTL d; glTF baseColorFactor's alpha
  glm::vec3 specular{0.0f};       // MTL Ks
  float shininess = 0.0f;         // MTL Ns
  float ior = 1.5f;               // MTL Ni; KHR_materials_ior
  int illum = -1;                 // MTL illum; -1: none given
  glm::vec3 emission{0.0f};       // MTL Ke; glTF emissiveFactor times KHR_materials_emissive_strength
  float metallic = 0.0f;          // glTF
  float roughness = 1.0f;         // glTF
  float transmission = 0.0f;      // KHR_materials_transmission
  std::string alpha_mode = "OPAQUE";  // glTF: OPAQUE, MASK, BLEND
  float alpha_cutoff = 0.5f;
  int texture = -1;               // the base colour's (map_Kd, baseColorTexture): into Model::textures
};

struct ModelTexture {
  std::string name;       // as the material names it: a file name, or "*N" for an embedded one
  std::string file;       // the file beside the model (a path), or empty when embedded
  std::string bytes;      // an embedded image's encoded bytes (PNG, JPEG), or empty
  std::string format;     // and their format's extension ("png", "jpg"), as the file hints it
  shading::Wrap wrap_u = shading::Wrap::repeat, wrap_v = shading::Wrap::repeat;
};

// One primitive of one node instance, in world space (the node transforms applied).
struct ModelPart {
  TriangleMesh mesh;
  uint32_t material = 0;  // into Model::materials
  std::string node;       // the node it came from, for messages
};

struct ModelLight {
  enum class Kind { point, spot, directional } kind = Kind::point;
  std::string name;
  glm::vec3 position{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // spot and directional: where the light goes
  glm::vec3 color{1.0f};                   // colour times intensity, as the file gives it
};

struct ModelCamera {
  std::string name;
  CameraSpec spec;
};

struct Model {
  std::vector<ModelPart> parts;
  std::vector<AuthoredMaterial> materials;
  std::vector<ModelTexture> textures;
  std::vector<ModelCamera> cameras;
  std::vector<ModelLight> lights;
  std::vector<std::string> warnings;  // what was read but not as authored, one line each
  size_t triangle_count() const;
};

// The model file's file extensions (lower case): what `render`/`serve` take as a scene.
bool is_model_file(const std::string& path);

// Throws UserError (located at `json_path` of `scene_file`) when the file cannot be read, is
// not one of the formats, or holds no triangles.
Model load_model_file(const std::string& path, const std::string& scene_file, const std::string& json_path);
// The same in this process (tests, and the child).
Model load_model_file_here(const std::string& path, const std::string& scene_file, const std::string& json_path);

}  // namespace frameless
