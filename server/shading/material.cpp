#include "shading/material.h"

#include <fmt/format.h>

namespace frameless::shading {
namespace {
std::string rgb(glm::vec3 c) { return fmt::format("[{}, {}, {}]", c.x, c.y, c.z); }

struct Describe {
  std::string operator()(const Diffuse& m) const { return "diffuse{color=" + rgb(m.color) + "}"; }
  std::string operator()(const Metal& m) const {
    return fmt::format("metal{{color={}, phong_exponent={}}}", rgb(m.color), m.phong_exponent);
  }
  std::string operator()(const Dielectric& m) const {
    return fmt::format("dielectric{{ior={}, extinction={}, phong_exponent={}, highlight={}}}", m.ior,
                       rgb(m.extinction), m.phong_exponent, rgb(m.highlight));
  }
  std::string operator()(const Polished& m) const {
    return fmt::format("polished{{color={}, ior={}, phong_exponent={}}}", rgb(m.color), m.ior, m.phong_exponent);
  }
  std::string operator()(const Emissive& m) const { return "emissive{color=" + rgb(m.color) + "}"; }
};
}  // namespace

std::string to_string(const Material& material) { return std::visit(Describe{}, material); }

}  // namespace frameless::shading
