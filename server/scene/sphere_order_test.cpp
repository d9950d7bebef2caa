#include "scene/sphere_order.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "scene/sphere_set.h"

namespace frameless {
namespace {

bool less(const glm::vec4& a, const glm::vec4& b) {
  return std::lexicographical_compare(&a.x, &a.x + 4, &b.x, &b.x + 4);
}

// The mean diagonal of the boxes around each eight consecutive centres.
double mean_eight_diagonal(const std::vector<glm::vec4>& s) {
  double sum = 0;
  size_t n = 0;
  for (size_t begin = 0; begin + 8 <= s.size(); begin += 8, ++n) {
    glm::vec3 lo(HUGE_VALF), hi(-HUGE_VALF);
    for (size_t i = begin; i < begin + 8; ++i) lo = glm::min(lo, glm::vec3(s[i])), hi = glm::max(hi, glm::vec3(s[i]));
    sum += glm::length(hi - lo);
  }
  return sum / double(n);
}

TEST(SphereOrder, TheSameSpheresWithEveryEightNearEachOther) {
  SphereSetRecipe recipe;
  recipe.count = 100000;
  recipe.lower = {-3, -1, -2};
  recipe.upper = {3, 1, 2};
  const std::vector<glm::vec4> random = generate_sphere_set(recipe);
  std::vector<glm::vec4> sorted = random;
  sort_along_morton_curve(sorted);
  ASSERT_EQ(sorted.size(), random.size());
  std::vector<glm::vec4> a = random, b = sorted;
  std::sort(a.begin(), a.end(), less);
  std::sort(b.begin(), b.end(), less);
  EXPECT_EQ(a, b) << "a permutation: no sphere lost, none doubled";
  // Uniform centres: eight of them at random span about the box; eight consecutive on the curve
  // span a cell of about 8 / 100000 of its volume, 0.02 of its side.
  const double before = mean_eight_diagonal(random), after = mean_eight_diagonal(sorted);
  EXPECT_LT(after, 0.1 * before) << "eights span " << after << " against " << before << " in the generator's order";
}

TEST(SphereOrder, AnyOrderOfTheSameSpheresGivesTheSameOrder) {
  SphereSetRecipe recipe;
  recipe.count = 5000;
  std::vector<glm::vec4> one = generate_sphere_set(recipe);
  one.push_back(one[17]);  // a duplicate: equal codes go by index, a tie either way is the same sphere
  std::vector<glm::vec4> two = one;
  std::reverse(two.begin(), two.end());
  sort_along_morton_curve(one);
  sort_along_morton_curve(two);
  EXPECT_EQ(one, two);
}

TEST(SphereOrder, AllCentresAtOnePointOrOneSphereAreLeftAsTheyAre) {
  std::vector<glm::vec4> same(20, glm::vec4(1, 2, 3, 0.5f));
  for (size_t i = 0; i < same.size(); ++i) same[i].w = 0.1f + 0.01f * float(i);
  std::vector<glm::vec4> sorted = same;
  sort_along_morton_curve(sorted);
  EXPECT_EQ(sorted, same) << "one code for all: the order of the indices";
  std::vector<glm::vec4> single{glm::vec4(0, 0, 0, 1)};
  sort_along_morton_curve(single);
  EXPECT_EQ(single.size(), 1u);
}

}  // namespace
}  // namespace frameless
