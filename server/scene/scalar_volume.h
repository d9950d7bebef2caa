#pragma once
// A scalar field sampled on a regular 3D grid (CT densities, simulation output, a synthetic
// test signal), the input of isosurface rendering (isosurface.h). Samples are kept as float
// whatever the file held, x fastest, then y, then z. The grid spans a box in world space, its
// corner samples on the box's corners.
//
// Read from a raw file (sizes and sample type given by the scene) or a NRRD file (the header
// says them: http://teem.sourceforge.net/nrrd/format.html; raw encoding, attached or a detached
// data file beside the header), or built from a recipe: the Marschner-Lobb test signal
// (Marschner and Lobb 1994) or the distance from the grid's centre.

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "scene/scene_budget.h"
#include "util/user_error.h"

namespace frameless {

inline constexpr int kMaxVolumeSide = 4096;
inline constexpr size_t kMaxVolumeFileBytes = size_t(4) << 30;

struct ScalarVolume {
  glm::ivec3 size{0};          // samples per axis, each >= 2
  glm::vec3 spacing{1.0f};     // the distance between samples along each axis (NRRD spacings)
  std::vector<float> values;   // size.x * size.y * size.z

  float at(int x, int y, int z) const {
    return values[(size_t(z) * size_t(size.y) + size_t(y)) * size_t(size.x) + size_t(x)];
  }
  size_t sample_count() const { return size_t(size.x) * size_t(size.y) * size_t(size.z); }
  // The smallest and largest sample.
  glm::vec2 range() const;
  // The grid's extent in the spacing's units: (size - 1) * spacing.
  glm::vec3 extent() const;
};

enum class SampleType { int8, uint8, int16, uint16, float32, float64 };
size_t sample_bytes(SampleType type);
// The scene file's names for them: "int8", "uint8", "int16", "uint16", "float32", "float64".
SampleType parse_sample_type(std::string_view name, const InputLocation& where);

struct RawVolumeLayout {
  glm::ivec3 size{0};
  SampleType type = SampleType::uint8;
  bool big_endian = false;
  size_t header_bytes = 0;  // skipped at the start of the file
};

// Each throws UserError at `where` (the scene's object) on any problem with the file, and
// charges the samples to the budget before allocating them.
ScalarVolume read_raw_volume(const std::string& path, const RawVolumeLayout& layout, const InputLocation& where,
                             SceneBudget* budget);
ScalarVolume read_nrrd_volume(const std::string& path, const InputLocation& where, SceneBudget* budget);

// The NRRD header's fields this reader uses, parsed from the text before the blank line.
struct NrrdHeader {
  RawVolumeLayout layout;
  glm::vec3 spacing{1.0f};
  std::string data_file;  // empty: the data follows the header in the same file
  size_t header_end = 0;  // where the data starts when attached
};
// Throws UserError at `where` naming the problem ("NRRD: encoding \"gzip\" is not supported").
NrrdHeader parse_nrrd_header(std::string_view text, const InputLocation& where);

enum class VolumeShape {
  marschner_lobb,   // rho(x, y, z) on [-1, 1]^3, in [0, 1]; its classic isovalue is 0.5
  sphere_distance,  // |p| for p in [-1, 1]^3: the isosurface of value r is a sphere of radius r
};
struct VolumeRecipe {
  VolumeShape shape = VolumeShape::marschner_lobb;
  int samples = 41;      // per axis (Marschner and Lobb used 40^3)
  float frequency = 6.0f;  // Marschner-Lobb f_M
  float alpha = 0.25f;     // Marschner-Lobb alpha
};
// The field of the recipe at p in [-1, 1]^3.
float volume_signal(const VolumeRecipe& recipe, glm::vec3 p);
ScalarVolume generate_volume(const VolumeRecipe& recipe);

}  // namespace frameless
