#include "render/still.h"

#include <gtest/gtest.h>

#include "formats/scene_file.h"

namespace frameless {
namespace {

TEST(Still, ThreadCountDoesNotChangeThePicture) {
  Scene scene = load_builtin_scene();
  StillSettings one{.width = 48, .height = 36, .samples_per_pixel = 2, .threads = 1};
  StillSettings two = one;
  two.threads = 2;
  StillResult a = render_still(scene, scene.camera, one);
  StillResult b = render_still(scene, scene.camera, two);
  ASSERT_EQ(a.image.pixels.size(), b.image.pixels.size());
  for (size_t i = 0; i < a.image.pixels.size(); ++i) ASSERT_EQ(a.image.pixels[i], b.image.pixels[i]) << "pixel " << i;
  EXPECT_EQ(a.rays.primary, 48u * 36u * 2u);
  EXPECT_EQ(a.rays.total(), b.rays.total());
}

TEST(Still, SamplePositionsStayInsideThePixelAndSpreadOut) {
  EXPECT_EQ(sample_position(0, 1), glm::vec2(0.5f));
  const int n = 64;
  int quadrants[4] = {};
  for (int i = 0; i < n; ++i) {
    glm::vec2 s = sample_position(i, n);
    ASSERT_GE(s.x, 0.0f);
    ASSERT_LT(s.x, 1.0f);
    ASSERT_GE(s.y, 0.0f);
    ASSERT_LT(s.y, 1.0f);
    ++quadrants[(s.x >= 0.5f) + 2 * (s.y >= 0.5f)];
  }
  for (int q : quadrants) EXPECT_NEAR(q, n / 4, 3) << "each quadrant gets about a quarter";
}

}  // namespace
}  // namespace frameless
