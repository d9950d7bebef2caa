#include "util/oct_normal.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <random>

namespace frameless {
namespace {

TEST(OctNormal, EveryDirectionComesBackWithinItsStatedError) {
  std::mt19937 rng(5);
  std::normal_distribution<float> g;
  double worst = 0.0;
  auto check = [&](glm::vec3 n) {
    n = glm::normalize(n);
    const glm::vec3 back = glm::normalize(decode_oct_normal(encode_oct_normal(n)));
    // In double, from the cross product: acos of a float dot near 1 is off by 5e-4 alone.
    const glm::dvec3 a(n), b(back);
    const double angle = std::atan2(glm::length(glm::cross(a, b)), glm::dot(a, b));
    worst = std::max(worst, angle);
    EXPECT_LT(angle, 1e-4) << n.x << " " << n.y << " " << n.z;
  };
  for (int i = 0; i < 200000; ++i) check(glm::vec3(g(rng), g(rng), g(rng)));
  // The axes, the octahedron's folds and the lower hemisphere's corners.
  for (glm::vec3 n : {glm::vec3(1, 0, 0), glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0), glm::vec3(0, -1, 0), glm::vec3(0, 0, 1),
                      glm::vec3(0, 0, -1), glm::vec3(1, 1, 0), glm::vec3(-1, 1, -1e-6f), glm::vec3(1, -1, -1),
                      glm::vec3(-1, -1, -1)})
    check(n);
  std::cout << "[ oct ] worst angle " << worst << " rad\n";
}

}  // namespace
}  // namespace frameless
