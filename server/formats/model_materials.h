#pragma once
// The one table from a model's authored materials (formats/model_file.h: MTL, glTF 2.0
// metallic-roughness) to the renderer's (shading/material.h); docs/models.md prints it. The
// first row that matches wins:
//
//   emission > 0 (Ke, emissiveFactor)            -> Emissive (and the surface is a light)
//   glTF transmission > 0; MTL illum 4, 6, 7 or 9,
//     or d < 1                                    -> Dielectric, ior = Ni / KHR_materials_ior
//   glTF metallic >= 0.5                          -> Metal, colour = base colour, Phong exponent
//                                                    from roughness
//   MTL illum 3, 5 or 8 (reflection) and Ks > 0    -> Metal (colour Ks, exponent Ns) where Ks
//                                                    outweighs Kd, else Polished (Kd under a coat)
//   glTF roughness < 0.5; MTL Ks > 0 (highlight)  -> Polished, colour = base colour / Kd
//   otherwise                                     -> Diffuse, colour = base colour / Kd
//
// The base colour's texture (baseColorTexture, map_Kd) goes with Diffuse, Metal and Polished.

#include <glm/vec3.hpp>

#include "formats/model_file.h"
#include "shading/material.h"

namespace frameless {

// The renderer's material for it. Its texture index is the authored one (into
// Model::textures); the caller renumbers it into the scene's.
shading::Material project_material(const AuthoredMaterial& m);

// A Phong exponent for a glTF roughness (Walter et al. 2007: n = 2 / alpha^2 - 2, alpha =
// roughness^2), within [1, 10000].
float phong_exponent_of_roughness(float roughness);

// The colour an emitter shows when seen: its emission clamped to [0, 1] a channel (a path
// tracer's over-exposed light, white for the Cornell box's Ke 17 12 4).
glm::vec3 seen_emission(glm::vec3 emission);

}  // namespace frameless
