#include "shading/texture.h"

#include <cmath>
#include <glm/geometric.hpp>

#include "util/check.h"

namespace frameless::shading {
namespace {

// Texel index i of an axis of n texels under the wrap mode.
int wrap_index(int i, int n, Wrap wrap) {
  switch (wrap) {
    case Wrap::clamp: return i < 0 ? 0 : i >= n ? n - 1 : i;
    case Wrap::repeat: return ((i % n) + n) % n;
    case Wrap::mirror: {
      int period = 2 * n, k = ((i % period) + period) % period;
      return k < n ? k : period - 1 - k;
    }
  }
  return 0;
}

}  // namespace

ImageTexture::ImageTexture(int width, int height, std::vector<glm::vec3> texels, Wrap wrap_u, Wrap wrap_v,
                           glm::vec2 scale, glm::vec2 offset)
    : width_(width), height_(height), texels_(std::move(texels)), wrap_u_(wrap_u), wrap_v_(wrap_v), scale_(scale),
      offset_(offset) {
  FRAMELESS_CHECK(width > 0 && height > 0 && texels_.size() == size_t(width) * size_t(height));
}

glm::vec3 ImageTexture::texel(int x, int y) const {
  return texels_[size_t(wrap_index(y, height_, wrap_v_)) * size_t(width_) + size_t(wrap_index(x, width_, wrap_u_))];
}

glm::vec3 ImageTexture::lookup(glm::vec2 uv) const {
  glm::vec2 st = uv * scale_ + offset_;
  // Texel (i, j) has its centre at ((i + 0.5) / width, (j + 0.5) / height).
  float x = st.x * float(width_) - 0.5f, y = st.y * float(height_) - 0.5f;
  if (!std::isfinite(x) || !std::isfinite(y)) return texel(0, 0);
  float fx = std::floor(x), fy = std::floor(y);
  int x0 = int(fx), y0 = int(fy);
  float tx = x - fx, ty = y - fy;
  glm::vec3 top = (1.0f - tx) * texel(x0, y0) + tx * texel(x0 + 1, y0);
  glm::vec3 bottom = (1.0f - tx) * texel(x0, y0 + 1) + tx * texel(x0 + 1, y0 + 1);
  return (1.0f - ty) * top + ty * bottom;
}

glm::vec3 texture_color(const Texture& texture, glm::vec3 point, glm::vec2 uv) {
  struct Visit {
    glm::vec3 point;
    glm::vec2 uv;
    glm::vec3 operator()(const ImageTexture& t) const { return t.lookup(uv); }
    glm::vec3 operator()(const MarbleTexture& t) const {
      float turbulence = t.noise.turbulence(point * t.scale, t.octaves);
      float s = 0.5f + 0.5f * std::sin(point.x * t.frequency * 6.2831853f + t.strength * turbulence);
      return (1.0f - s) * t.a + s * t.b;
    }
    glm::vec3 operator()(const WoodTexture& t) const {
      glm::vec3 d = point - t.center;
      float radius = glm::length(d - glm::dot(d, t.axis) * t.axis);
      float rings = radius * t.rings + t.strength * t.noise.noise(point * t.scale);
      float s = rings - std::floor(rings);
      // Sharp late wood at the end of each ring, soft early wood after it.
      s = s * s * s;
      return (1.0f - s) * t.a + s * t.b;
    }
  };
  return std::visit(Visit{point, uv}, texture);
}

}  // namespace frameless::shading
