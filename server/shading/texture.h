#pragma once
// Textures that give a material its colour: images (looked up by the surface's (u, v): mesh
// UVs, spline parameters, a sphere's longitude and latitude) with bilinear filtering and a wrap
// mode per axis, and Perlin's solid textures (marble, wood), looked up by position in space.

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <variant>
#include <vector>

#include "shading/perlin_noise.h"

namespace frameless::shading {

enum class Wrap {
  repeat,  // the image tiles the plane
  clamp,   // the edge texels extend outward
  mirror,  // every other tile is flipped, so edges meet
};

class ImageTexture {
 public:
  // texels: row-major, bottom row first: v = 0 is the image's bottom edge, as in OBJ files and
  // OpenGL.
  ImageTexture(int width, int height, std::vector<glm::vec3> texels, Wrap wrap_u, Wrap wrap_v,
               glm::vec2 scale = {1, 1}, glm::vec2 offset = {0, 0});

  // Bilinear between the four texel centres around (u, v) * scale + offset.
  glm::vec3 lookup(glm::vec2 uv) const;

  int width() const { return width_; }
  int height() const { return height_; }

 private:
  glm::vec3 texel(int x, int y) const;

  int width_, height_;
  std::vector<glm::vec3> texels_;
  Wrap wrap_u_, wrap_v_;
  glm::vec2 scale_, offset_;
};

// Perlin's marble: bands of sin(x * frequency + turbulence * strength) across x, blending the two
// colours (Perlin 1985).
struct MarbleTexture {
  glm::vec3 a{0.9f, 0.9f, 0.85f}, b{0.25f, 0.25f, 0.3f};
  float scale = 4.0f;  // noise frequency per unit of length
  float frequency = 3.0f;  // band frequency per unit of length
  float strength = 4.0f;   // turbulence amplitude
  int octaves = 5;
  PerlinNoise noise;
};

// Wood: rings around an axis, bent by noise, blending the two colours.
struct WoodTexture {
  glm::vec3 a{0.75f, 0.52f, 0.3f}, b{0.45f, 0.27f, 0.12f};
  glm::vec3 center{0.0f};
  glm::vec3 axis{0.0f, 1.0f, 0.0f};  // unit
  float rings = 6.0f;     // per unit of radius
  float scale = 2.0f;     // noise frequency per unit of length
  float strength = 0.6f;  // ring distortion, in rings
  PerlinNoise noise;
};

using Texture = std::variant<ImageTexture, MarbleTexture, WoodTexture>;

// The texture's colour at a surface point with texture coordinates uv.
glm::vec3 texture_color(const Texture& texture, glm::vec3 point, glm::vec2 uv);

}  // namespace frameless::shading
