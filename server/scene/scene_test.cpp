#include "scene/scene.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

namespace frameless {
namespace {

Scene sphere_scene(glm::vec3 center, float radius) {
  SceneBuilder b;
  b.scene().materials.push_back(shading::Diffuse{});
  b.add_spheres({glm::vec4(center, radius)}, 0);
  return b.finish();
}

Scene triangle_scene() {
  SceneBuilder b;
  b.scene().materials.push_back(shading::Diffuse{});
  // Counter-clockwise seen from +z.
  b.add_triangles({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}, {{0, 1, 2}}, {}, 0);
  return b.finish();
}

TEST(SphereHit, FromOutsideHitsTheNearSide) {
  Scene s = sphere_scene({0, 0, -5}, 1);
  SurfaceHit hit;
  ASSERT_TRUE(s.intersect({{0, 0, 0}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.t, 4.0f, 1e-5f);
  EXPECT_LT(glm::length(hit.geometric_normal - glm::vec3(0, 0, 1)), 1e-5f) << "outward normal";
  EXPECT_LT(glm::length(hit.point - glm::vec3(0, 0, -4)), 1e-5f);
}

TEST(SphereHit, FromInsideHitsTheFarSideWithAnOutwardNormal) {
  Scene s = sphere_scene({0, 0, 0}, 2);
  SurfaceHit hit;
  glm::vec3 d = glm::normalize(glm::vec3(1, 1, 0));
  ASSERT_TRUE(s.intersect({{0, 0, 0}, d}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.t, 2.0f, 1e-5f);
  EXPECT_GT(glm::dot(hit.geometric_normal, d), 0.999f) << "the normal points out, along the ray";
}

TEST(SphereHit, GrazingRaysHitInsideTheRadiusAndMissOutsideIt) {
  Scene s = sphere_scene({0, 0, -10}, 1);
  SurfaceHit hit;
  ASSERT_TRUE(s.intersect({{0.9999f, 0, 0}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.point.z, -10.0f + std::sqrt(1.0f - 0.9999f * 0.9999f), 1e-3f);
  EXPECT_LT(std::abs(hit.geometric_normal.z), 0.02f) << "grazing: the normal is nearly perpendicular";
  EXPECT_FALSE(s.intersect({{1.0001f, 0, 0}, {0, 0, -1}}, 0, HUGE_VALF, hit));
}

TEST(SphereHit, RespectsTheRayInterval) {
  Scene s = sphere_scene({0, 0, -5}, 1);
  SurfaceHit hit;
  EXPECT_FALSE(s.intersect({{0, 0, 0}, {0, 0, -1}}, 0, 3.9f, hit));
  ASSERT_TRUE(s.intersect({{0, 0, 0}, {0, 0, -1}}, 4.1f, HUGE_VALF, hit));
  EXPECT_NEAR(hit.t, 6.0f, 1e-5f) << "starting past the near side finds the far side";
  EXPECT_FALSE(s.intersect({{0, 0, 0}, {0, 0, 1}}, 0, HUGE_VALF, hit)) << "behind the origin";
}

TEST(SphereHit, SpheresAddedInRunsAreOneObjectEachSphereWithItsOwnMaterial) {
  SceneBuilder b;
  for (int i = 0; i < 4; ++i) b.scene().materials.push_back(shading::Diffuse{});
  std::vector<SceneBuilder::SphereRun> runs;
  // Spheres along x at z = -5; the runs' material indices pick from {3, 1, 2}.
  runs.push_back({{glm::vec4(0, 0, -5, 0.4f), glm::vec4(1, 0, -5, 0.4f)}, {2, 0}});
  runs.push_back({{glm::vec4(2, 0, -5, 0.4f), glm::vec4(3, 0, -5, 0.4f), glm::vec4(4, 0, -5, 0.4f)}, {1, 1, 2}});
  const uint32_t lone = b.add_spheres({glm::vec4(5, 0, -5, 0.4f)}, 3);
  const uint32_t crowd = b.add_spheres(std::move(runs), {3, 1, 2});
  Scene s = b.finish();
  EXPECT_EQ(s.object_count(), 2u);
  const uint32_t expected[] = {2, 3, 1, 1, 2, 3};
  for (int i = 0; i < 6; ++i) {
    SurfaceHit hit;
    ASSERT_TRUE(s.intersect({{float(i), 0, 0}, {0, 0, -1}}, 0, HUGE_VALF, hit)) << "sphere " << i;
    EXPECT_EQ(hit.material, expected[i]) << "sphere " << i;
    EXPECT_EQ(hit.object, i < 5 ? crowd : lone) << "sphere " << i;
  }
}

TEST(TriangleHit, InsideHitsWithTheCounterClockwiseNormal) {
  Scene s = triangle_scene();
  SurfaceHit hit;
  ASSERT_TRUE(s.intersect({{0.25f, 0.25f, 3}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.t, 3.0f, 1e-6f);
  EXPECT_LT(glm::length(hit.geometric_normal - glm::vec3(0, 0, 1)), 1e-6f);
  // From behind, the geometric normal stays on its side.
  ASSERT_TRUE(s.intersect({{0.25f, 0.25f, -3}, {0, 0, 1}}, 0, HUGE_VALF, hit));
  EXPECT_GT(hit.geometric_normal.z, 0.99f);
}

TEST(TriangleHit, EdgesAndGrazingRays) {
  Scene s = triangle_scene();
  SurfaceHit hit;
  EXPECT_FALSE(s.intersect({{0.51f, 0.51f, 1}, {0, 0, -1}}, 0, HUGE_VALF, hit)) << "past the hypotenuse";
  EXPECT_TRUE(s.intersect({{0.49f, 0.49f, 1}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  // A ray in the triangle's plane never reports a hit with a bogus distance.
  if (s.intersect({{-1, 0.25f, 0}, {1, 0, 0}}, 0, HUGE_VALF, hit)) {
    EXPECT_TRUE(std::isfinite(hit.t));
  }
  // Nearly grazing but not parallel: hits at the analytic distance.
  glm::vec3 d = glm::normalize(glm::vec3(1, 0, -0.01f));
  ASSERT_TRUE(s.intersect({{-0.75f, 0.25f, 0.01f}, d}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.point.x, 0.25f, 1e-3f);
  EXPECT_NEAR(hit.point.z, 0.0f, 1e-5f);
}

TEST(Occlusion, SegmentsStopShortOfTheirEnd) {
  Scene s = sphere_scene({0, 0, -5}, 1);
  EXPECT_TRUE(s.occluded({0, 0, 0}, {0, 0, -1}, 0, 10));
  EXPECT_FALSE(s.occluded({0, 0, 0}, {0, 0, -1}, 0, 3.5f));
  EXPECT_FALSE(s.occluded({0, 0, 0}, {0, 1, 0}, 0, 10));
}

}  // namespace
}  // namespace frameless
