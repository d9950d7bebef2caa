#include "shading/texture.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <glm/geometric.hpp>

#include "image/image.h"
#include "formats/scene_file.h"

namespace frameless::shading {
namespace {

// 3 x 2 texels, bottom row first: values that make every bilinear weight visible.
ImageTexture small(Wrap u, Wrap v) {
  std::vector<glm::vec3> t = {glm::vec3(0), glm::vec3(1), glm::vec3(2),  // v = 0 row
                              glm::vec3(3), glm::vec3(4), glm::vec3(5)};
  return ImageTexture(3, 2, t, u, v);
}

// (u, v) of texel (i, j)'s centre.
glm::vec2 centre(float i, float j) { return {(i + 0.5f) / 3.0f, (j + 0.5f) / 2.0f}; }

TEST(ImageTexture, BilinearBetweenTexelCentres) {
  ImageTexture t = small(Wrap::clamp, Wrap::clamp);
  EXPECT_EQ(t.lookup(centre(0, 0)).x, 0.0f);
  EXPECT_EQ(t.lookup(centre(2, 1)).x, 5.0f);
  EXPECT_NEAR(t.lookup(centre(0.5f, 0)).x, 0.5f, 1e-5f);
  EXPECT_NEAR(t.lookup(centre(1, 0.5f)).x, 2.5f, 1e-5f);
  // A quarter of the way from texel 1 to 2 on both rows (1.25 and 4.25), three quarters up.
  EXPECT_NEAR(t.lookup(centre(1.25f, 0.75f)).x, 0.25f * 1.25f + 0.75f * 4.25f, 1e-5f);
}

TEST(ImageTexture, WrapModes) {
  ImageTexture repeat = small(Wrap::repeat, Wrap::repeat);
  ImageTexture clamp = small(Wrap::clamp, Wrap::clamp);
  ImageTexture mirror = small(Wrap::mirror, Wrap::mirror);
  for (glm::vec2 uv : {glm::vec2(0.1f, 0.3f), glm::vec2(0.77f, 0.9f), glm::vec2(0.5f, 0.5f)}) {
    EXPECT_NEAR(repeat.lookup(uv + glm::vec2(1, 0)).x, repeat.lookup(uv).x, 1e-4f);
    EXPECT_NEAR(repeat.lookup(uv + glm::vec2(-2, 3)).x, repeat.lookup(uv).x, 1e-4f);
    EXPECT_NEAR(mirror.lookup(-uv).x, mirror.lookup(uv).x, 1e-4f) << "mirrored about 0";
    EXPECT_NEAR(mirror.lookup(glm::vec2(2, 2) - uv).x, mirror.lookup(uv).x, 1e-4f) << "mirrored about 1";
  }
  // Past the edges, clamp holds the edge texels; repeat blends the two edges across the seam.
  EXPECT_EQ(clamp.lookup({-3.0f, centre(0, 0).y}).x, 0.0f);
  EXPECT_EQ(clamp.lookup({5.0f, centre(0, 1).y}).x, 5.0f);
  EXPECT_NEAR(repeat.lookup({0.0f, centre(0, 0).y}).x, 1.0f, 1e-5f) << "halfway between texel 2 and texel 0";
  EXPECT_NEAR(clamp.lookup({0.0f, centre(0, 0).y}).x, 0.0f, 1e-5f);
  EXPECT_NEAR(mirror.lookup({0.0f, centre(0, 0).y}).x, 0.0f, 1e-5f) << "texel 0 meets its mirror image";
}

TEST(ImageTexture, ScaleAndOffsetMoveTheLookup) {
  ImageTexture plain = small(Wrap::repeat, Wrap::repeat);
  ImageTexture tiled({3, 2, {glm::vec3(0), glm::vec3(1), glm::vec3(2), glm::vec3(3), glm::vec3(4), glm::vec3(5)},
                      Wrap::repeat, Wrap::repeat, {2, 2}, {0.25f, 0}});
  EXPECT_NEAR(tiled.lookup({0.1f, 0.2f}).x, plain.lookup({0.45f, 0.4f}).x, 1e-5f);
}

TEST(ImageTexture, SceneLoadsImagesWithVAtTheBottom) {
  // A 2 x 2 image, top row red/green, bottom row blue/white, on a quad.
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / "frameless_texture_test";
  fs::create_directories(dir);
  Image img(2, 2);
  img.at(0, 0) = {1, 0, 0};
  img.at(1, 0) = {0, 1, 0};
  img.at(0, 1) = {0, 0, 1};
  img.at(1, 1) = {1, 1, 1};
  write_image(img, (dir / "tex.png").string());
  Scene s = load_scene_json(nlohmann::json::parse(R"({
    "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "textures": {"t": {"type": "image", "file": "tex.png", "wrap": ["clamp", "mirror"]}},
    "materials": {"m": {"type": "diffuse", "texture": "t"}},
    "objects": [{"type": "quad", "corner": [-1, -1, 0], "edge1": [2, 0, 0], "edge2": [0, 2, 0], "material": "m"}]
  })"), "t.json", dir);
  ASSERT_EQ(s.textures.size(), 1u);
  const auto& t = std::get<ImageTexture>(s.textures[0]);
  EXPECT_EQ(glm::vec3(t.lookup({0.25f, 0.25f})), glm::vec3(0, 0, 1)) << "bottom left";
  EXPECT_EQ(glm::vec3(t.lookup({0.75f, 0.75f})), glm::vec3(0, 1, 0)) << "top right";
  // The quad's hit carries its uv: the ray through its upper-left quarter sees red.
  SurfaceHit hit;
  ASSERT_TRUE(s.intersect({{-0.5f, 0.5f, 5}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.uv.x, 0.25f, 1e-5f);
  EXPECT_NEAR(hit.uv.y, 0.75f, 1e-5f);
  // Near, not equal: the hit's uv carries the intersector's rounding, which differs between
  // the instruction sets Embree picks on different CPUs.
  const glm::vec3 seen = texture_color(s.textures[0], hit.point, hit.uv);
  EXPECT_LT(glm::length(seen - glm::vec3(1, 0, 0)), 1e-5f) << seen.x << " " << seen.y << " " << seen.z;
}

TEST(PerlinNoise, DeterministicForASeedAndZeroOnTheLattice) {
  PerlinNoise a(7), b(7), c(8);
  int differ = 0;
  double sum = 0, sum_sq = 0;
  const int n = 20000;
  for (int i = 0; i < n; ++i) {
    glm::vec3 p(float(i) * 0.0731f, float(i % 97) * 0.113f, float(i % 13) * 0.37f + 0.5f);
    float v = a.noise(p);
    EXPECT_EQ(v, b.noise(p)) << "the same seed gives the same noise";
    differ += v != c.noise(p);
    EXPECT_LE(std::abs(v), 1.05f);
    sum += v;
    sum_sq += double(v) * v;
  }
  EXPECT_GT(differ, n * 9 / 10) << "another seed gives other noise";
  EXPECT_NEAR(sum / n, 0.0, 0.05) << "no bias";
  EXPECT_GT(sum_sq / n, 0.01) << "not flat";
  for (int x = -3; x <= 3; ++x)
    for (int y = -2; y <= 2; ++y) EXPECT_EQ(a.noise(glm::vec3(float(x), float(y), 5.0f)), 0.0f);
  // Continuous: a small step changes it a little.
  for (float t = 0.0f; t < 10.0f; t += 0.173f) {
    glm::vec3 p(t, 0.3f * t, 1.7f);
    EXPECT_LT(std::abs(a.noise(p) - a.noise(p + glm::vec3(1e-3f))), 0.01f);
  }
  // Values recorded when the noise was written pin the algorithm and the shuffle, so every
  // machine and standard library sees the same marble for a seed.
  EXPECT_NEAR(PerlinNoise(1).noise({0.5f, 0.25f, 0.75f}), 0.106194496f, 1e-6f);
  EXPECT_NEAR(PerlinNoise(42).noise({3.3f, -1.7f, 0.2f}), 0.187662497f, 1e-6f);
}

TEST(SolidTextures, MarbleAndWoodBlendTheirColoursDeterministically) {
  MarbleTexture marble;
  marble.noise = PerlinNoise(3);
  WoodTexture wood;
  wood.noise = PerlinNoise(3);
  wood.strength = 0.0f;  // pure rings
  for (int i = 0; i < 500; ++i) {
    glm::vec3 p(std::sin(float(i)) * 3.0f, float(i) * 0.01f, std::cos(float(i) * 0.7f) * 2.0f);
    for (const Texture& t : {Texture(marble), Texture(wood)}) {
      glm::vec3 c = texture_color(t, p, {0, 0});
      EXPECT_EQ(c, texture_color(t, p, {0, 0}));
      // Between its two colours, channel by channel.
      const glm::vec3 a = std::holds_alternative<MarbleTexture>(t) ? marble.a : wood.a;
      const glm::vec3 b = std::holds_alternative<MarbleTexture>(t) ? marble.b : wood.b;
      for (int k = 0; k < 3; ++k) {
        EXPECT_GE(c[k], std::min(a[k], b[k]) - 1e-5f);
        EXPECT_LE(c[k], std::max(a[k], b[k]) + 1e-5f);
      }
    }
  }
  // Undisturbed rings repeat every 1 / rings along the radius and do not change along the axis.
  for (float r = 0.05f; r < 2.0f; r += 0.0371f) {
    glm::vec3 here(r, 0, 0), next(r + 1.0f / wood.rings, 0, 0), up(r, 3.0f, 0);
    EXPECT_LT(glm::length(texture_color(wood, here, {}) - texture_color(wood, next, {})), 1e-3f);
    EXPECT_LT(glm::length(texture_color(wood, here, {}) - texture_color(wood, up, {})), 1e-5f);
  }
}

}  // namespace
}  // namespace frameless::shading
