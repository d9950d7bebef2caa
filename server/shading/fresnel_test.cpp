#include "shading/fresnel.h"

#include <gtest/gtest.h>

namespace frameless::shading {
namespace {

TEST(Schlick, NormalIncidenceGivesR0AndGrazingGivesOne) {
  float r0 = schlick_r0(1.5f);
  EXPECT_NEAR(r0, 0.04f, 1e-6f);
  EXPECT_NEAR(schlick(1.0f, r0), r0, 1e-7f);
  EXPECT_NEAR(schlick(0.0f, r0), 1.0f, 1e-7f);
  // Monotonic in between.
  float previous = 1.0f;
  for (float c = 0.05f; c <= 1.0f; c += 0.05f) {
    EXPECT_LE(schlick(c, r0), previous);
    previous = schlick(c, r0);
  }
}

TEST(Dielectric, ReflectedAndTransmittedSumToOne) {
  glm::vec3 n(0, 1, 0);
  for (float eta : {1.0f / 1.5f, 1.5f, 1.0f / 1.33f}) {
    for (float angle = 0.0f; angle < 1.5f; angle += 0.1f) {
      glm::vec3 d(std::sin(angle), -std::cos(angle), 0);
      DielectricSplit s = dielectric_split(d, n, eta, schlick_r0(1.5f));
      EXPECT_NEAR(s.ks + s.kt, 1.0f, 1e-6f) << "eta " << eta << " angle " << angle;
      EXPECT_GE(s.ks, 0.0f);
      EXPECT_GE(s.kt, 0.0f);
    }
  }
}

TEST(Dielectric, TotalInternalReflectionPastTheCriticalAngle) {
  glm::vec3 n(0, 1, 0);
  float eta = 1.5f;  // leaving glass
  float critical = std::asin(1.0f / eta);
  glm::vec3 beyond(std::sin(critical + 0.01f), -std::cos(critical + 0.01f), 0);
  DielectricSplit s = dielectric_split(beyond, n, eta, schlick_r0(eta));
  EXPECT_FALSE(s.refraction);
  EXPECT_EQ(s.ks, 1.0f);
  EXPECT_EQ(s.kt, 0.0f);
  glm::vec3 before(std::sin(critical - 0.01f), -std::cos(critical - 0.01f), 0);
  EXPECT_TRUE(dielectric_split(before, n, eta, schlick_r0(eta)).refraction);
}

TEST(Dielectric, LeavingUsesTheTransmittedCosine) {
  // Leaving glass at angle a, Schlick takes the cosine of the refracted angle b, so the
  // reflectance equals that of entering at b: the approximation is symmetric.
  glm::vec3 n(0, 1, 0);
  float a = 0.3f;
  glm::vec3 d(std::sin(a), -std::cos(a), 0);
  DielectricSplit leaving = dielectric_split(d, n, 1.5f, schlick_r0(1.5f));
  ASSERT_TRUE(leaving.refraction);
  float b = std::acos(leaving.refraction->cos_transmitted);
  EXPECT_NEAR(std::sin(b), 1.5f * std::sin(a), 1e-5f) << "Snell's law";
  glm::vec3 entering_dir(std::sin(b), -std::cos(b), 0);
  DielectricSplit entering = dielectric_split(entering_dir, n, 1.0f / 1.5f, schlick_r0(1.5f));
  EXPECT_NEAR(leaving.ks, entering.ks, 1e-5f);
}

TEST(Refract, FollowsSnellsLaw) {
  glm::vec3 n(0, 1, 0);
  float angle = 0.6f;
  glm::vec3 d(std::sin(angle), -std::cos(angle), 0);
  auto r = refract(d, n, 1.0f / 1.33f);
  ASSERT_TRUE(r);
  EXPECT_NEAR(r->direction.x, std::sin(angle) / 1.33f, 1e-5f);
  EXPECT_LT(r->direction.y, 0.0f);
  EXPECT_NEAR(glm::length(r->direction), 1.0f, 1e-6f);
}

TEST(Reflect, MirrorsAboutTheNormal) {
  glm::vec3 r = reflect(glm::normalize(glm::vec3(1, -1, 0)), glm::vec3(0, 1, 0));
  EXPECT_LT(glm::length(r - glm::normalize(glm::vec3(1, 1, 0))), 1e-6f);
}

}  // namespace
}  // namespace frameless::shading
