#pragma once
// The paper's material classes (section 3.1, PAPER-NOTES.md): each stores only the
// coefficients its terms of Equation 1 use, so shading computes only non-zero terms.

#include <glm/vec3.hpp>
#include <string>
#include <variant>

namespace frameless::shading {

// kh = ks = kt = 0: L = kd la + s kd le max(0, n.l).
struct Diffuse {
  glm::vec3 color{0.8f};  // kd
  int texture = -1;       // >= 0: kd comes from the scene's texture of this index
};

// kd = kt = 0, kh = ks = the metal colour: plain Whitted.
struct Metal {
  glm::vec3 color{0.9f};  // kh = ks
  float phong_exponent = 60.0f;
  int texture = -1;  // >= 0: the colour comes from the scene's texture of this index
};

// Glass, water: ks by Schlick, kt = 1 - ks, Beer-Lambert attenuation inside, and a Phong
// highlight suggesting the specular reflection of an area light.
struct Dielectric {
  float ior = 1.5f;
  glm::vec3 extinction{0.0f};  // sigma per channel, per unit distance inside the medium
  float phong_exponent = 200.0f;
  glm::vec3 highlight{1.0f};  // kh
  int texture = -1;           // always -1: glass takes no texture
};

// The coupled model of Shirley et al. 1997: a diffuse base under a clear coat whose ks follows
// Schlick; the diffuse part fades with angle so energy is conserved.
struct Polished {
  glm::vec3 color{0.5f};  // kd
  float ior = 1.5f;       // of the coat, giving R0
  float phong_exponent = 100.0f;
  int texture = -1;  // >= 0: kd comes from the scene's texture of this index
};

// A surface that shines (a model's emitter: MTL Ke, glTF emissive): seen, it is its colour; no
// light shades it. The scene's lights made from such surfaces (scene/emitter_light.h) are what
// light the rest.
struct Emissive {
  glm::vec3 color{1.0f};  // the radiance seen, in the picture's values
  int texture = -1;       // always -1
};

using Material = std::variant<Diffuse, Metal, Dielectric, Polished, Emissive>;

std::string to_string(const Material& material);

}  // namespace frameless::shading
