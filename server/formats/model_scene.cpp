#include "formats/model_scene.h"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <glm/geometric.hpp>
#include <glm/gtc/matrix_inverse.hpp>
#include <glm/trigonometric.hpp>
#include <memory>

#include "formats/model_materials.h"
#include "image/image.h"
#include "scene/emitter_light.h"
#include "util/input_file.h"

namespace frameless {

namespace {

float largest(glm::vec3 v) { return std::max({v.x, v.y, v.z}); }

// The part in the placement: vertices and normals moved, the winding kept outward.
TriangleMesh placed(const TriangleMesh& mesh, const glm::mat4& transform) {
  TriangleMesh out = mesh;
  if (transform == glm::mat4(1.0f)) return out;
  const glm::mat3 normal_matrix = glm::inverseTranspose(glm::mat3(transform));
  for (glm::vec3& v : out.vertices) v = glm::vec3(transform * glm::vec4(v, 1.0f));
  for (glm::vec3& n : out.normals) n = glm::normalize(normal_matrix * n);
  if (glm::determinant(glm::mat3(transform)) < 0.0f)
    for (glm::uvec3& t : out.triangles) std::swap(t.y, t.z);
  return out;
}

// The texture as the scene's image texture, or a note and -1 (the material's flat colour).
int decode_texture(const ModelTexture& t, Scene& scene, SceneBudget& budget, const InputLocation& where) {
  bool over_budget = false;
  auto charge = [&](int w, int h) {
    over_budget = true;  // until the charge returns
    budget.charge(uint64_t(w) * uint64_t(h), SceneBudget::kBytesPerTexel, where,
                  fmt::format("texture \"{}\", a {}x{} image", t.name, w, h));
    over_budget = false;
  };
  Image image;
  try {
    if (!t.bytes.empty()) {
      image = read_image_bytes(t.bytes, fmt::format("{}.{}", t.name, t.format.empty() ? "png" : t.format), charge);
    } else {
      check_input_file(t.file, kMaxImageFileBytes, where, "texture");
      image = read_image(t.file, charge);
    }
  } catch (const UserError& e) {
    // Over the budget is the scene's error; a texture that cannot be read is the model's flaw.
    if (over_budget) throw;
    scene.notes.push_back(fmt::format("texture \"{}\" cannot be read ({}): its material's flat colour instead",
                                      t.name, e.problem()));
    return -1;
  }
  std::vector<glm::vec3> texels;
  texels.reserve(image.pixels.size());
  for (int y = image.height - 1; y >= 0; --y)
    for (int x = 0; x < image.width; ++x) texels.push_back(image.at(x, y));
  scene.textures.push_back(shading::ImageTexture(image.width, image.height, std::move(texels), t.wrap_u, t.wrap_v));
  scene.texture_names.push_back(t.name);
  return int(scene.textures.size()) - 1;
}

shading::Material with_texture(shading::Material m, int texture) {
  std::visit(
      [&](auto& v) {
        if constexpr (requires { v.texture = texture; }) {
          if (v.texture >= 0) v.texture = texture;
        }
      },
      m);
  return m;
}

}  // namespace

PlacedModel add_model(SceneBuilder& builder, SceneBudget& budget, const Model& model, const ModelPlacement& placement,
                      const InputLocation& where) {
  Scene& scene = builder.scene();
  for (const std::string& w : model.warnings) scene.notes.push_back(w);
  budget.charge(model.triangle_count(), SceneBudget::kBytesPerTriangle, where,
                fmt::format("{} triangles", model.triangle_count()));

  // Each model material the parts use, once: the scene's override, or the table's material.
  std::vector<int64_t> scene_material(model.materials.size(), -1);
  std::vector<int> scene_texture(model.textures.size(), -2);  // -2: not decoded yet
  for (const ModelPart& part : model.parts) {
    const AuthoredMaterial& authored = model.materials[part.material];
    int64_t& id = scene_material[part.material];
    if (id >= 0) continue;
    if (auto it = placement.material_overrides.find(authored.name); it != placement.material_overrides.end()) {
      id = it->second;
      continue;
    }
    shading::Material material = project_material(authored);
    if (authored.texture >= 0 && size_t(authored.texture) < model.textures.size()) {
      int& t = scene_texture[size_t(authored.texture)];
      if (t == -2) t = decode_texture(model.textures[size_t(authored.texture)], scene, budget, where);
      material = with_texture(material, t);
    } else {
      material = with_texture(material, -1);
    }
    if (authored.alpha_mode != "OPAQUE")
      scene.notes.push_back(fmt::format("material \"{}\": alphaMode {} is drawn opaque", authored.name,
                                        authored.alpha_mode));
    id = int64_t(scene.materials.size());
    scene.materials.push_back(material);
    scene.material_names.push_back(authored.name.empty() ? fmt::format("model material {}", part.material)
                                                         : authored.name);
  }

  PlacedModel out;
  for (const ModelPart& part : model.parts) {
    TriangleMesh mesh = placed(part.mesh, placement.transform);
    for (const glm::vec3& v : mesh.vertices) out.bounds.extend(v);
    builder.add_triangles(mesh.vertices, mesh.triangles, mesh.normals, uint32_t(scene_material[part.material]),
                          mesh.uvs);
  }
  // Emitters whose material a scene material overrode are not lights (lights_of_model).
  out.lights = lights_of_model(model, placement, out.bounds, scene.notes);
  for (const ModelCamera& c : model.cameras) {
    ModelCamera moved = c;
    moved.spec.eye = glm::vec3(placement.transform * glm::vec4(c.spec.eye, 1.0f));
    moved.spec.look_at = glm::vec3(placement.transform * glm::vec4(c.spec.look_at, 1.0f));
    const glm::vec3 up = glm::vec3(placement.transform * glm::vec4(c.spec.up, 0.0f));
    moved.spec.up = glm::length(up) > 0.0f ? glm::normalize(up) : c.spec.up;
    out.cameras.push_back(moved);
  }
  return out;
}

std::vector<Light> lights_of_model(const Model& model, const ModelPlacement& placement, const Bounds& bounds,
                                   std::vector<std::string>& notes) {
  std::vector<Light> lights;
  // Emitters: one light per emissive material, over all the parts that wear it.
  float brightest = 0.0f;
  for (const AuthoredMaterial& m : model.materials)
    if (!placement.material_overrides.contains(m.name)) brightest = std::max(brightest, largest(m.emission));
  for (size_t i = 0; i < model.materials.size() && brightest > 0.0f; ++i) {
    const AuthoredMaterial& m = model.materials[i];
    if (!(largest(m.emission) > 0.0f) || placement.material_overrides.contains(m.name)) continue;
    auto surface = std::make_shared<EmitterSurface>();
    for (const ModelPart& part : model.parts)
      if (part.material == i) surface->add(placed(part.mesh, placement.transform));
    if (!(surface->area() > 0.0f)) continue;
    lights.push_back(emitter_light(std::move(surface), m.emission / brightest));
  }
  const float far = 100.0f * std::max(bounds.diagonal(), 1.0f);
  for (const ModelLight& l : model.lights) {
    const float scale = largest(l.color);
    if (!(scale > 0.0f)) continue;
    Light light;
    light.color = l.color / scale;
    const glm::vec3 position = glm::vec3(placement.transform * glm::vec4(l.position, 1.0f));
    const glm::vec3 direction = glm::vec3(placement.transform * glm::vec4(l.direction, 0.0f));
    switch (l.kind) {
      case ModelLight::Kind::point: light.position = position; break;
      case ModelLight::Kind::spot:
        light.position = position;
        notes.push_back(fmt::format("light \"{}\": a spot light, lit as a point light (no cone)", l.name));
        break;
      case ModelLight::Kind::directional:
        light.position = bounds.center() - far * glm::normalize(direction);
        notes.push_back(fmt::format("light \"{}\": a directional light, lit as a point light far away", l.name));
        break;
    }
    lights.push_back(light);
  }
  if (lights.size() > kMaxLights) {
    notes.push_back(fmt::format("{} lights in the model: the first {} light it", lights.size(), kMaxLights));
    lights.resize(kMaxLights);
  }
  return lights;
}

CameraSpec framing_camera(const Bounds& bounds) {
  CameraSpec c;
  c.fov_degrees = 45.0f;
  const glm::vec3 centre = bounds.empty() ? glm::vec3(0.0f) : bounds.center();
  const float radius = std::max(0.5f * bounds.diagonal(), 1e-3f);
  const float distance = radius / std::sin(glm::radians(c.fov_degrees) / 2.0f);
  c.look_at = centre;
  c.eye = centre + glm::vec3(0.0f, 0.0f, distance);
  c.up = {0.0f, 1.0f, 0.0f};
  return c;
}

}  // namespace frameless
