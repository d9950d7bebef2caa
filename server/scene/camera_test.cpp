#include "scene/camera.h"

#include <gtest/gtest.h>

#include <random>

#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

namespace frameless {
namespace {

TEST(Camera, CentreRayLooksAtTheTarget) {
  CameraSpec spec{.eye = {1, 2, 3}, .look_at = {4, 2, -1}, .up = {0, 1, 0}, .fov_degrees = 50};
  Camera camera(spec, 64, 48);
  Ray r = camera.ray(32, 24);
  EXPECT_LT(glm::length(r.direction - glm::normalize(spec.look_at - spec.eye)), 1e-6f);
  EXPECT_EQ(r.origin, spec.eye);
}

TEST(Camera, VerticalFieldOfViewSpansTheImageHeight) {
  CameraSpec spec{.eye = {0, 0, 0}, .look_at = {0, 0, -1}, .up = {0, 1, 0}, .fov_degrees = 60};
  Camera camera(spec, 200, 100);
  float top = glm::degrees(std::acos(glm::dot(camera.ray(100, 0).direction, glm::vec3(0, 0, -1))));
  EXPECT_NEAR(top, 30.0f, 1e-3f);
  EXPECT_GT(camera.ray(100, 0).direction.y, 0.0f) << "row 0 is the top of the image";
  EXPECT_GT(camera.ray(200, 50).direction.x, 0.0f) << "the last column is on the right";
  // Square pixels: the horizontal half-angle follows the aspect ratio.
  float right = std::atan(camera.ray(200, 50).direction.x / -camera.ray(200, 50).direction.z);
  EXPECT_NEAR(std::tan(right), 2.0f * std::tan(glm::radians(30.0f)), 1e-5f);
}

TEST(Camera, ProblemsNameTheField) {
  CameraSpec good;
  EXPECT_FALSE(find_camera_problem(good));
  CameraSpec zero_up = good;
  zero_up.up = {0, 0, 0};
  EXPECT_EQ(find_camera_problem(zero_up)->field, "up");
  CameraSpec parallel_up = good;
  parallel_up.up = good.look_at - good.eye;
  EXPECT_EQ(find_camera_problem(parallel_up)->field, "up");
  CameraSpec same = good;
  same.look_at = same.eye;
  EXPECT_EQ(find_camera_problem(same)->field, "look_at");
  for (float fov : {0.0f, -5.0f, 180.0f, 200.0f, NAN}) {
    CameraSpec f = good;
    f.fov_degrees = fov;
    ASSERT_TRUE(find_camera_problem(f)) << fov;
    EXPECT_EQ(find_camera_problem(f)->field, "fov") << fov;
  }
  CameraSpec nan_eye = good;
  nan_eye.eye.x = NAN;
  EXPECT_EQ(find_camera_problem(nan_eye)->field, "eye");
}

TEST(Camera, ProjectInvertsRay) {
  CameraSpec spec{{1.0f, 2.0f, 7.0f}, {0.2f, 0.5f, -1.0f}, {0.0f, 1.0f, 0.1f}, 50.0f};
  Camera camera(spec, 320, 240);
  for (float px : {0.0f, 17.25f, 160.0f, 319.5f})
    for (float py : {0.0f, 99.75f, 239.0f}) {
      Ray r = camera.ray(px, py);
      float x, y, z;
      ASSERT_TRUE(camera.project(r.origin + 3.7f * r.direction, x, y, z));
      EXPECT_NEAR(x, px, 1e-3f) << "at " << px << ", " << py;
      EXPECT_NEAR(y, py, 1e-3f) << "at " << px << ", " << py;
      EXPECT_GT(z, 0.0f);
    }
  float x, y, z;
  EXPECT_FALSE(camera.project(spec.eye - camera.forward(), x, y, z)) << "a point behind the eye";
}

}  // namespace
}  // namespace frameless

namespace frameless {
namespace {

TEST(Camera, RaysAtManyPositionsAreRayAtEachBitForBit) {
  const Camera camera(CameraSpec{glm::vec3(1.5f, 2.0f, 7.0f), glm::vec3(-0.3f, 0.4f, 0.0f), glm::vec3(0, 1, 0), 37.0f}, 641,
                      479);
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.0f, 641.0f);
  for (int n : {1, 3, 8, 16}) {
    float x[16], y[16];
    Ray got[16];
    for (int i = 0; i < n; ++i) x[i] = u(rng), y[i] = u(rng) * 479.0f / 641.0f;
    camera.rays(x, y, n, got);
    for (int i = 0; i < n; ++i) {
      const Ray want = camera.ray(x[i], y[i]);
      EXPECT_EQ(got[i].origin, want.origin);
      EXPECT_EQ(got[i].direction, want.direction) << n << " rays, ray " << i;
    }
  }
}

}  // namespace
}  // namespace frameless
