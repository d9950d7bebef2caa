#include "scene/sphere_set.h"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include "util/splitmix64.h"
#include "util/user_error.h"

namespace frameless {

std::vector<glm::vec4> read_sphere_set(const std::string& path, const std::string& scene_file,
                                       const std::string& json_path) {
  InputLocation where{scene_file, json_path};
  std::ifstream in(path, std::ios::binary);
  if (!in) throw UserError(where, fmt::format("cannot open sphere set \"{}\": {}", path, std::strerror(errno)));
  char magic[8] = {};
  uint64_t count = 0;
  in.read(magic, 8);
  in.read(reinterpret_cast<char*>(&count), 8);
  if (!in || std::memcmp(magic, kSphereSetMagic, 8) != 0)
    throw UserError(where, fmt::format("\"{}\" is not a sphere set (no FLSPHR01 header)", path));
  in.seekg(0, std::ios::end);
  uint64_t body = uint64_t(in.tellg()) - 16;
  if (body != count * 16)
    throw UserError(where, fmt::format("sphere set \"{}\" says {} spheres but holds {} bytes of them", path, count, body));
  if (count == 0) throw UserError(where, fmt::format("sphere set \"{}\" is empty", path));
  std::vector<glm::vec4> spheres(count);
  in.seekg(16);
  in.read(reinterpret_cast<char*>(spheres.data()), std::streamsize(count * 16));
  if (!in) throw UserError(where, fmt::format("cannot read sphere set \"{}\"", path));
  for (uint64_t i = 0; i < count; ++i) {
    const glm::vec4& s = spheres[i];
    if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z) || !std::isfinite(s.w) || !(s.w > 0))
      throw UserError(where, fmt::format("sphere {} of \"{}\" is invalid (non-finite, or radius <= 0)", i, path));
  }
  return spheres;
}

void write_sphere_set(const std::string& path, const std::vector<glm::vec4>& spheres) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw UserError({path, ""}, fmt::format("cannot write: {}", std::strerror(errno)));
  uint64_t count = spheres.size();
  out.write(kSphereSetMagic, 8);
  out.write(reinterpret_cast<const char*>(&count), 8);
  out.write(reinterpret_cast<const char*>(spheres.data()), std::streamsize(count * 16));
  if (!out) throw UserError({path, ""}, "cannot write the whole file");
}

std::vector<glm::vec4> generate_sphere_set(const SphereSetRecipe& recipe) {
  SplitMix64 rng(recipe.seed);
  std::vector<glm::vec4> spheres(recipe.count);
  glm::vec3 extent = recipe.upper - recipe.lower;
  for (glm::vec4& s : spheres) {
    float x = rng.uniform(), y = rng.uniform(), z = rng.uniform(), r = rng.uniform();
    s = glm::vec4(recipe.lower + extent * glm::vec3(x, y, z),
                  recipe.min_radius + (recipe.max_radius - recipe.min_radius) * r);
  }
  return spheres;
}

}  // namespace frameless
