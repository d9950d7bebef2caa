// Image regression: small renders of scenes/ (and the built-in scene) against reference images in
// tests/regression/references/. Regenerate them (after an intended change to the look) with
//   make regen-references
// Tolerance: a mean channel difference of at most 0.5/255 and at most 0.5% of pixels with a
// channel more than 8/255 off. That admits float differences across CPUs (Embree picks its
// kernels by instruction set) and nothing a person would see.

#include <gtest/gtest.h>

#include <filesystem>

#include "image/image.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless {
namespace {

namespace fs = std::filesystem;

constexpr double kMeanTolerance = 0.5;
constexpr double kPixelThreshold = 8.0;
constexpr double kPixelFraction = 0.005;

class ImageRegression : public testing::TestWithParam<const char*> {};

TEST_P(ImageRegression, MatchesTheReference) {
  fs::path root(FRAMELESS_SOURCE_DIR);
  fs::path dir = root / "tests" / "regression";
  std::string name = GetParam();
  Scene scene = name == "default" ? load_builtin_scene() : load_scene_file((root / "scenes" / (name + ".json")).string());
  Image reference = read_image((dir / "references" / (name + ".png")).string());
  StillSettings settings{.width = reference.width, .height = reference.height,
                         .samples_per_pixel = scene.settings.samples_per_pixel, .threads = 2};
  Image rendered = render_still(scene, scene.camera, settings).image;
  // Quantize as the reference was, so the comparison sees what a PNG holds.
  for (glm::vec3& p : rendered.pixels) p = glm::round(glm::clamp(p, 0.0f, 1.0f) * 255.0f) / 255.0f;
  ImageDifference d = compare_images(rendered, reference, kPixelThreshold);
  EXPECT_LE(d.mean, kMeanTolerance) << name << ": " << d.to_string();
  EXPECT_LE(d.fraction_over, kPixelFraction) << name << ": " << d.to_string();
}

INSTANTIATE_TEST_SUITE_P(Scenes, ImageRegression, testing::Values("default", "materials", "hemispheres", "gem"));

}  // namespace
}  // namespace frameless
