#include "formats/model_materials.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>

namespace frameless {

namespace {

float largest(glm::vec3 v) { return std::max({v.x, v.y, v.z}); }

// MTL's illumination models (Wavefront's list): which ask for a ray-traced reflection, which
// for refraction.
bool mtl_reflects(int illum) { return illum == 3 || illum == 5 || illum == 8; }
bool mtl_refracts(int illum) { return illum == 4 || illum == 6 || illum == 7 || illum == 9; }

float phong_exponent_of_shininess(float ns) { return std::clamp(ns, 1.0f, 10000.0f); }

}  // namespace

float phong_exponent_of_roughness(float roughness) {
  const float alpha = std::max(roughness * roughness, 1e-3f);
  return std::clamp(2.0f / (alpha * alpha) - 2.0f, 1.0f, 10000.0f);
}

glm::vec3 seen_emission(glm::vec3 emission) { return glm::clamp(emission, glm::vec3(0.0f), glm::vec3(1.0f)); }

shading::Material project_material(const AuthoredMaterial& m) {
  const glm::vec3 base = glm::clamp(m.diffuse, glm::vec3(0.0f), glm::vec3(1.0f));
  const float ior = m.ior >= 1.0f && m.ior <= 4.0f ? m.ior : 1.5f;
  if (largest(m.emission) > 0.0f) return shading::Emissive{.color = seen_emission(m.emission)};
  if (m.gltf ? m.transmission > 0.0f : (mtl_refracts(m.illum) || m.opacity < 1.0f)) {
    shading::Dielectric d;
    d.ior = ior;
    return d;
  }
  if (m.gltf && m.metallic >= 0.5f) {
    shading::Metal metal;
    metal.color = base;
    metal.phong_exponent = phong_exponent_of_roughness(m.roughness);
    metal.texture = m.texture;
    return metal;
  }
  const glm::vec3 ks = glm::clamp(m.specular, glm::vec3(0.0f), glm::vec3(1.0f));
  if (!m.gltf && mtl_reflects(m.illum) && largest(ks) > 0.0f) {
    if (largest(ks) >= largest(base)) {
      shading::Metal metal;
      metal.color = ks;
      metal.phong_exponent = phong_exponent_of_shininess(m.shininess);
      metal.texture = -1;  // map_Kd colours the diffuse part, which a metal has not
      return metal;
    }
  }
  const bool glossy = m.gltf ? m.roughness < 0.5f : largest(ks) > 0.0f;
  if (glossy) {
    shading::Polished p;
    p.color = base;
    p.ior = m.gltf ? ior : 1.5f;
    p.phong_exponent = m.gltf ? phong_exponent_of_roughness(m.roughness) : phong_exponent_of_shininess(m.shininess);
    p.texture = m.texture;
    return p;
  }
  return shading::Diffuse{.color = base, .texture = m.texture};
}

}  // namespace frameless
