#pragma once
// The ambient term la of Equation 1: a constant, or the paper's two hemispheres of colours A
// and B around an axis (section 3.1.1), in the original system's form or the exact view
// factor of Nusselt's analog. See PAPER-NOTES.md, "Ambient".

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <string>

namespace frameless::shading {

struct Ambient {
  enum class Kind { constant, hemispheres };
  // original: la = (1 - sin/2) A + (sin/2) B when cos > 0, mirrored below;
  // view_factor: la = ((1 + cos)/2) A + ((1 - cos)/2) B.
  enum class Form { original, view_factor };

  Kind kind = Kind::constant;
  Form form = Form::view_factor;
  glm::vec3 a{0.0f};  // the constant colour, or hemisphere A (around +axis)
  glm::vec3 b{0.0f};  // hemisphere B (around -axis)
  glm::vec3 axis{0.0f, 1.0f, 0.0f};  // unit

  // The ambient light reaching a surface with unit normal n.
  glm::vec3 at(glm::vec3 n) const {
    if (kind == Kind::constant) return a;
    float cos_theta = glm::clamp(glm::dot(n, axis), -1.0f, 1.0f);
    if (form == Form::view_factor) return 0.5f * (1.0f + cos_theta) * a + 0.5f * (1.0f - cos_theta) * b;
    float half_sin = 0.5f * std::sqrt(std::max(0.0f, 1.0f - cos_theta * cos_theta));
    if (cos_theta > 0.0f) return (1.0f - half_sin) * a + half_sin * b;
    return half_sin * a + (1.0f - half_sin) * b;
  }
};

}  // namespace frameless::shading
