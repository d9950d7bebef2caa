#include "scene/crack_spheres.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "scene/scene_budget.h"
#include "scene/scene_file.h"
#include "util/json_reader.h"
#include "util/user_error.h"

namespace frameless {
namespace {

CrackRecipe small_block() {
  CrackRecipe r;
  r.count = 40000;
  r.lower = {-2, -1, -1};
  r.upper = {2, 1, 1};
  r.opening = 0.1f;
  r.bins = 6;
  return r;
}

TEST(CrackSpheres, ALatticeOfAboutTheCountFillsTheBlock) {
  CrackRecipe r = small_block();
  CrackSpheres c = generate_crack_spheres(r);
  const glm::ivec3 l = crack_lattice(r);
  EXPECT_EQ(c.lattice, l);
  const double points = double(l.x) * l.y * l.z;
  EXPECT_NEAR(points / double(r.count), 1.0, 0.1) << l.x << "x" << l.y << "x" << l.z;
  EXPECT_EQ(c.count(), uint64_t(points)) << "the crack moves particles, it removes none";
  ASSERT_EQ(c.bins.size(), 6u);
  const float slack = 0.2f * c.spacing;
  for (const auto& bin : c.bins)
    for (const glm::vec4& s : bin) {
      ASSERT_GT(s.w, 0.4f * c.spacing);
      ASSERT_LT(s.w, 0.5f * c.spacing) << "particles do not overlap their neighbours' centres";
      for (int a = 0; a < 3; ++a) {
        const float grow = a == 1 ? 0.5f * r.opening * 2.0f + slack : slack;
        ASSERT_GE(s[a], r.lower[a] - grow);
        ASSERT_LE(s[a], r.upper[a] + grow);
      }
    }
}

TEST(CrackSpheres, TheCrackIsOpenBehindItsFrontAndClosedAhead) {
  CrackRecipe r = small_block();
  CrackSpheres c = generate_crack_spheres(r);
  int near_plane_ahead = 0;
  for (const auto& bin : c.bins)
    for (const glm::vec4& s : bin) {
      const float u = crack_half_opening(r, s.x, s.z);
      if (u > 2.0f * c.spacing) {
        // Every centre stays at least the half-opening from the plane, less the jitter.
        ASSERT_GE(std::abs(s.y), u - 0.13f * c.spacing) << "a particle in the gap at " << s.x << "," << s.z;
      }
      if (s.x > crack_front_x(r, s.z) + 2.0f * c.spacing && std::abs(s.y) < c.spacing) ++near_plane_ahead;
    }
  EXPECT_GT(near_plane_ahead, 50) << "ahead of the front the material is whole";
  // The opening grows as the square root of the distance behind the front.
  const float front = crack_front_x(r, 0.0f);
  const float u1 = crack_half_opening(r, front - 0.1f, 0.0f), u4 = crack_half_opening(r, front - 0.4f, 0.0f);
  EXPECT_NEAR(u4 / u1, 2.0f, 1e-4f);
  EXPECT_EQ(crack_half_opening(r, front + 0.01f, 0.0f), 0.0f);
  EXPECT_NEAR(crack_half_opening(r, r.lower.x, 0.0f), 0.5f * r.opening * 2.0f, 1e-5f) << "widest at the face";
  EXPECT_GT(crack_front_x(r, 0.0f), crack_front_x(r, 0.9f)) << "the front bows ahead in the middle";
}

TEST(CrackSpheres, StressBinsRiseTowardTheFront) {
  CrackRecipe r = small_block();
  CrackSpheres c = generate_crack_spheres(r);
  std::vector<double> mean_distance;
  for (const auto& bin : c.bins) {
    ASSERT_FALSE(bin.empty());
    double sum = 0;
    for (const glm::vec4& s : bin) sum += std::hypot(s.x - crack_front_x(r, s.z), double(s.y));
    mean_distance.push_back(sum / double(bin.size()));
  }
  for (size_t i = 1; i < mean_distance.size(); ++i)
    EXPECT_LT(mean_distance[i], mean_distance[i - 1]) << "bin " << i << " is no nearer the front than bin " << i - 1;
  EXPECT_GT(c.bins[0].size(), c.bins.back().size()) << "most of the block is at the far-field stress";
}

TEST(CrackSpheres, TheSameSeedGivesTheSameSpheres) {
  CrackRecipe r = small_block();
  r.count = 3000;
  CrackSpheres a = generate_crack_spheres(r), b = generate_crack_spheres(r);
  r.seed = 2;
  CrackSpheres d = generate_crack_spheres(r);
  ASSERT_EQ(a.bins.size(), b.bins.size());
  for (size_t i = 0; i < a.bins.size(); ++i) EXPECT_EQ(a.bins[i], b.bins[i]);
  EXPECT_NE(a.bins[0], d.bins[0]);
}

std::string load_error(const std::string& object) {
  nlohmann::json doc = nlohmann::json::parse(R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "materials": {"cool": {"type": "diffuse"}, "hot": {"type": "diffuse", "color": [1, 0, 0]}}})");
  doc["objects"].push_back(nlohmann::json::parse(object));
  try {
    Scene s = load_scene_json(doc, "t.json", std::filesystem::temp_directory_path());
    return "(loaded " + std::to_string(s.object_count()) + " objects of " + std::to_string(s.primitive_count()) +
           " primitives)";
  } catch (const UserError& e) {
    return e.what();
  }
}

TEST(CrackSpheres, TheSceneObjectTakesOneMaterialPerBin) {
  EXPECT_EQ(load_error(R"({"type": "sphere_set", "materials": ["cool", "hot"],
      "generate": {"shape": "crack", "count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1]}})"),
            "(loaded 2 objects of 1000 primitives)");
  EXPECT_NE(load_error(R"({"type": "sphere_set", "material": "cool",
      "generate": {"shape": "crack", "count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1]}})")
                .find("/objects/0/material: a crack's spheres take \"materials\""),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "sphere_set", "materials": ["cool", "warm"],
      "generate": {"shape": "crack", "count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1]}})")
                .find("/objects/0/materials/1: unknown material \"warm\""),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "sphere_set", "materials": ["cool"],
      "generate": {"count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1], "radius": [0.01, 0.02]}})")
                .find("/objects/0/materials: \"materials\" (one per stress bin) is for the crack generator"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "sphere_set", "materials": ["cool"],
      "generate": {"shape": "crack", "count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1], "opening": 0.5}})")
                .find("/objects/0/generate/opening"),
            std::string::npos);
  // The lattice's spheres are charged to the budget before any is made.
  const size_t limit = SceneBudget::default_limit();
  SceneBudget::set_default_limit(size_t(1) << 20);
  const std::string over = load_error(R"({"type": "sphere_set", "materials": ["cool"],
      "generate": {"shape": "crack", "count": 100000, "min": [-1, -1, -1], "max": [1, 1, 1]}})");
  SceneBudget::set_default_limit(limit);
  EXPECT_NE(over.find("/objects/0/generate: 97336 spheres (46 x 46 x 46)"), std::string::npos) << over;
  EXPECT_NE(over.find("exceed the scene budget"), std::string::npos) << over;
}

}  // namespace
}  // namespace frameless
