#include "scene/sphere_set.h"

#include <fmt/format.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>

#include "util/input_file.h"
#include "util/progress.h"
#include "util/splitmix64.h"
#include "util/user_error.h"

namespace frameless {

std::vector<glm::vec4> read_sphere_set(const std::string& path, const std::string& scene_file,
                                       const std::string& json_path, SceneBudget* budget) {
  InputLocation where{scene_file, json_path};
  InputFile in(path, kMaxSphereSetFileBytes, where, "sphere set");
  char magic[8] = {};
  uint64_t count = 0;
  if (in.size() < 16) throw UserError(where, fmt::format("\"{}\" is not a sphere set (no FLSPHR01 header)", path));
  in.read(magic, 8);
  in.read(&count, 8);
  if (std::memcmp(magic, kSphereSetMagic, 8) != 0)
    throw UserError(where, fmt::format("\"{}\" is not a sphere set (no FLSPHR01 header)", path));
  const uint64_t body = uint64_t(in.size()) - 16;
  // Compared by division, so no count (2^60 + 1, say) can wrap the product.
  if (body % 16 != 0 || body / 16 != count)
    throw UserError(where, fmt::format("sphere set \"{}\" says {} spheres but holds {} bytes of them", path, count, body));
  if (count == 0) throw UserError(where, fmt::format("sphere set \"{}\" is empty", path));
  if (budget) budget->charge(count, SceneBudget::kBytesPerSphere, where, fmt::format("{} spheres", count));
  std::vector<glm::vec4> spheres(count);
  in.read(spheres.data(), size_t(count) * 16);
  for (uint64_t i = 0; i < count; ++i) {
    const glm::vec4& s = spheres[i];
    if (!std::isfinite(s.x) || !std::isfinite(s.y) || !std::isfinite(s.z) || !std::isfinite(s.w) || !(s.w > 0))
      throw UserError(where, fmt::format("sphere {} of \"{}\" is invalid (non-finite, or radius <= 0)", i, path));
    if (std::abs(s.x) > kMaxSphereCoordinate || std::abs(s.y) > kMaxSphereCoordinate ||
        std::abs(s.z) > kMaxSphereCoordinate || s.w > kMaxSphereCoordinate)
      throw UserError(where, fmt::format("sphere {} of \"{}\" lies beyond +-{:g}", i, path, kMaxSphereCoordinate));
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
  progress::Task task("generating spheres", recipe.count, "spheres");
  constexpr size_t kReportEvery = size_t(1) << 16;
  for (size_t i = 0; i < spheres.size(); ++i) {
    float x = rng.uniform(), y = rng.uniform(), z = rng.uniform(), r = rng.uniform();
    spheres[i] = glm::vec4(recipe.lower + extent * glm::vec3(x, y, z),
                           recipe.min_radius + (recipe.max_radius - recipe.min_radius) * r);
    if ((i + 1) % kReportEvery == 0) task.set(i + 1);
  }
  return spheres;
}

}  // namespace frameless
