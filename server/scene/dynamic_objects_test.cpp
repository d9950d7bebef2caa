#include "scene/dynamic_objects.h"

#include <gtest/gtest.h>

#include <glm/geometric.hpp>

namespace frameless {
namespace {

TEST(BouncingSphere, StartsWhereItIsAndKeepsItsSpeed) {
  const glm::vec3 start(1.0f, 3.0f, -2.0f);
  for (float speed : {0.0f, 2.0f, -4.0f}) {
    BouncingSphere b = BouncingSphere::starting_at(start, 0.5f, {0, 1, 0}, 0.0f, 9.81f, speed);
    EXPECT_NEAR(glm::length(b.center_at(0.0f) - start), 0.0f, 1e-5f) << "speed " << speed;
    float h = 1e-3f;
    float measured = (b.center_at(h).y - b.center_at(-h).y) / (2 * h);
    EXPECT_NEAR(measured, speed, 0.02f) << "initial vertical speed";
    // Energy is kept: the peak is where the ball's speed runs out.
    EXPECT_NEAR(b.peak, 2.5f + speed * speed / (2 * 9.81f), 1e-4f);
  }
}

TEST(BouncingSphere, TouchesTheFloorOncePerPeriodAndNeverSinksIntoIt) {
  BouncingSphere b = BouncingSphere::starting_at({0, 2, 0}, 0.25f, {0, 1, 0}, 0.5f, 9.81f, 0.0f);
  const float T = b.period();
  EXPECT_NEAR(T, 2.0f * std::sqrt(2.0f * 1.25f / 9.81f), 1e-5f);
  float lowest = HUGE_VALF;
  for (int i = 0; i <= 10000; ++i) {
    float t = 3.0f * T * float(i) / 10000.0f;
    float bottom = b.center_at(t).y - b.radius;
    EXPECT_GE(bottom, 0.5f - 1e-5f) << "t " << t;
    lowest = std::min(lowest, bottom);
    EXPECT_NEAR(b.center_at(t + T).y, b.center_at(t).y, 1e-4f) << "periodic, t " << t;
    EXPECT_EQ(b.center_at(t).x, 0.0f);
  }
  EXPECT_NEAR(lowest, 0.5f, 1e-3f) << "it reaches the floor";
}

TEST(DynamicObjects, RaysMeetTheBallWhereItIsAtTheirTime) {
  DynamicObjects objects;
  BouncingSphere b = BouncingSphere::starting_at({0, 3, 0}, 0.5f, {0, 1, 0}, 0.0f, 9.81f, 0.0f);
  b.object = 7;
  objects.add(b);
  const float T = b.period();
  DynamicHit hit;
  // A horizontal ray at the ball's starting height sees it at time 0, not half a period later.
  float t_max = HUGE_VALF;
  ASSERT_TRUE(objects.intersect({-5, 3, 0}, {1, 0, 0}, 0.0f, t_max, 0.0f, hit));
  EXPECT_NEAR(hit.t, 4.5f, 1e-4f);
  EXPECT_EQ(hit.object, 7u);
  EXPECT_NEAR(glm::length(hit.normal - glm::vec3(-1, 0, 0)), 0.0f, 1e-4f);
  t_max = HUGE_VALF;
  EXPECT_FALSE(objects.intersect({-5, 3, 0}, {1, 0, 0}, 0.0f, t_max, T / 2, hit)) << "it is on the floor then";
  EXPECT_TRUE(objects.occluded({-5, 0.5f, 0}, {1, 0, 0}, 0.0f, 10.0f, T / 2));
  EXPECT_FALSE(objects.occluded({-5, 0.5f, 0}, {1, 0, 0}, 0.0f, 4.0f, T / 2)) << "the segment ends before it";
}

}  // namespace
}  // namespace frameless
