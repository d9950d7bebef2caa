#include "shading/ambient.h"

#include <gtest/gtest.h>

namespace frameless::shading {
namespace {

const glm::vec3 A(1.0f, 0.5f, 0.0f), B(0.0f, 0.25f, 1.0f);

Ambient hemispheres(Ambient::Form form) {
  return Ambient{.kind = Ambient::Kind::hemispheres, .form = form, .a = A, .b = B, .axis = {0, 0, 1}};
}

glm::vec3 normal_at(float theta) { return {std::sin(theta), 0.0f, std::cos(theta)}; }

void expect_near(glm::vec3 got, glm::vec3 want, const char* what) {
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-6f) << what << " channel " << i;
}

TEST(Ambient, BothFormsGiveAAtZeroMeanAtHalfPiAndBAtPi) {
  for (Ambient::Form form : {Ambient::Form::original, Ambient::Form::view_factor}) {
    Ambient a = hemispheres(form);
    expect_near(a.at(normal_at(0.0f)), A, "theta 0");
    expect_near(a.at(normal_at(float(M_PI) / 2)), 0.5f * (A + B), "theta pi/2");
    expect_near(a.at(normal_at(float(M_PI))), B, "theta pi");
  }
}

TEST(Ambient, ViewFactorBetween) {
  // theta = pi/3: cos = 1/2, so ((1 + 1/2)/2) A + ((1 - 1/2)/2) B = 0.75 A + 0.25 B.
  expect_near(hemispheres(Ambient::Form::view_factor).at(normal_at(float(M_PI) / 3)), 0.75f * A + 0.25f * B,
              "theta pi/3");
}

TEST(Ambient, OriginalFormBetween) {
  // theta = pi/3: sin = sqrt(3)/2, cos > 0: (1 - sin/2) A + (sin/2) B.
  float h = std::sqrt(3.0f) / 4.0f;
  expect_near(hemispheres(Ambient::Form::original).at(normal_at(float(M_PI) / 3)), (1 - h) * A + h * B, "pi/3");
  // theta = 2pi/3: cos < 0: (sin/2) A + (1 - sin/2) B.
  expect_near(hemispheres(Ambient::Form::original).at(normal_at(2 * float(M_PI) / 3)), h * A + (1 - h) * B, "2pi/3");
}

TEST(Ambient, ConstantIgnoresTheNormal) {
  Ambient a{.kind = Ambient::Kind::constant, .a = A};
  expect_near(a.at(normal_at(0.0f)), A, "0");
  expect_near(a.at(normal_at(2.0f)), A, "2");
}

}  // namespace
}  // namespace frameless::shading
