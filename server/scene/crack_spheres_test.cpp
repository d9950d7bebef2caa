#include "scene/crack_spheres.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "scene/scene_budget.h"
#include "formats/scene_file.h"
#include "util/json_reader.h"
#include "util/user_error.h"

namespace frameless {
namespace {

// The spheres of each stress bin, in the order they are stored.
std::vector<std::vector<glm::vec4>> by_bin(const CrackSpheres& c, int bins) {
  std::vector<std::vector<glm::vec4>> out(static_cast<size_t>(bins));
  for (const CrackSpheres::Run& run : c.runs) {
    EXPECT_EQ(run.bins.size(), run.spheres.size());
    for (size_t i = 0; i < run.spheres.size(); ++i) {
      EXPECT_LT(int(run.bins[i]), bins);
      out.at(run.bins[i]).push_back(run.spheres[i]);
    }
  }
  return out;
}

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
  const float slack = 0.2f * c.spacing;
  for (const auto& bin : by_bin(c, 6))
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
  for (const auto& bin : by_bin(c, r.bins))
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
  const auto bins = by_bin(c, r.bins);
  for (const auto& bin : bins) {
    ASSERT_FALSE(bin.empty());
    double sum = 0;
    for (const glm::vec4& s : bin) sum += std::hypot(s.x - crack_front_x(r, s.z), double(s.y));
    mean_distance.push_back(sum / double(bin.size()));
  }
  for (size_t i = 1; i < mean_distance.size(); ++i)
    EXPECT_LT(mean_distance[i], mean_distance[i - 1]) << "bin " << i << " is no nearer the front than bin " << i - 1;
  EXPECT_GT(bins[0].size(), bins.back().size()) << "most of the block is at the far-field stress";
}

TEST(CrackSpheres, TheSameSeedGivesTheSameSpheres) {
  CrackRecipe r = small_block();
  r.count = 3000;
  CrackSpheres a = generate_crack_spheres(r), b = generate_crack_spheres(r);
  r.seed = 2;
  CrackSpheres d = generate_crack_spheres(r);
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].spheres, b.runs[i].spheres);
    EXPECT_EQ(a.runs[i].bins, b.runs[i].bins);
  }
  EXPECT_NE(a.runs[0].spheres, d.runs[0].spheres);
}

TEST(CrackSpheres, TheSameSpheresInTheSameRunsOnAnyNumberOfCores) {
  CrackRecipe r = small_block();
  const CrackSpheres one = generate_crack_spheres(r, 1), three = generate_crack_spheres(r, 3);
  ASSERT_GT(one.runs.size(), 1u) << "the test needs several runs";
  ASSERT_EQ(one.runs.size(), three.runs.size());
  for (size_t i = 0; i < one.runs.size(); ++i) {
    EXPECT_EQ(one.runs[i].spheres, three.runs[i].spheres) << "run " << i;
    EXPECT_EQ(one.runs[i].bins, three.runs[i].bins) << "run " << i;
  }
}

TEST(CrackSpheres, NeighboursInMemoryAreNeighboursInSpaceAlongEveryAxis) {
  // Stored brick by brick (8^3 lattice points): 512 spheres in a row lie within two bricks'
  // width along x and z (the crack's opening moves them along y) except where a row of bricks
  // ends; in a row-major order nearly every 512 would run across the whole block in x.
  CrackRecipe r = small_block();
  const CrackSpheres c = generate_crack_spheres(r);
  const float bound = 2.0f * 8.0f * c.spacing + 0.3f * c.spacing;
  int windows = 0, wide = 0;
  for (const CrackSpheres::Run& run : c.runs)
    for (size_t begin = 0; begin + 512 <= run.spheres.size(); begin += 31, ++windows) {
      glm::vec3 lo(HUGE_VALF), hi(-HUGE_VALF);
      for (size_t i = begin; i < begin + 512; ++i) {
        lo = glm::min(lo, glm::vec3(run.spheres[i]));
        hi = glm::max(hi, glm::vec3(run.spheres[i]));
      }
      wide += hi.x - lo.x > bound || hi.z - lo.z > bound;
    }
  ASSERT_GT(windows, 1000);
  EXPECT_LT(wide, windows / 2) << wide << " of " << windows << " runs of 512 spheres span more than two bricks";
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

TEST(CrackSpheres, EveryEightSpheresOfABrickAreOneBlock) {
  // SphereGroups makes a BVH leaf of each eight: in 2x2x2 blocks their centres lie within a
  // spacing and the jitter (0.12 of it each way) along x and z (along y the crack's opening moves
  // them); rows of eight along x would span seven spacings. The lattice, 54 x 27 x 27, cuts the
  // blocks of the bricks at its y and z edges (3 points deep), and only its last corner brick
  // (6 x 3 x 3) has a count that is no multiple of eight: the last run's end.
  CrackRecipe r = small_block();
  const CrackSpheres c = generate_crack_spheres(r);
  ASSERT_EQ(c.lattice, glm::ivec3(54, 27, 27));
  const float bound = 1.25f * c.spacing;
  size_t eights = 0, blocks = 0;
  for (const CrackSpheres::Run& run : c.runs) {
    EXPECT_EQ(run.spheres.size() % 8, &run == &c.runs.back() ? 54u % 8 : 0u);
    for (size_t begin = 0; begin + 8 <= run.spheres.size(); begin += 8, ++eights) {
      glm::vec3 lo(HUGE_VALF), hi(-HUGE_VALF);
      for (size_t i = begin; i < begin + 8; ++i) {
        lo = glm::min(lo, glm::vec3(run.spheres[i]));
        hi = glm::max(hi, glm::vec3(run.spheres[i]));
      }
      blocks += hi.x - lo.x <= bound && hi.z - lo.z <= bound;
    }
  }
  // (24/27)^2 of the spheres lie in bricks whose blocks are whole.
  EXPECT_GT(double(blocks), 0.75 * double(eights)) << blocks << " of " << eights << " eights are 2x2x2 blocks";
}

TEST(CrackSpheres, TheSceneObjectTakesOneMaterialPerBin) {
  EXPECT_EQ(load_error(R"({"type": "sphere_set", "materials": ["cool", "hot"],
      "generate": {"shape": "crack", "count": 1000, "min": [-1, -1, -1], "max": [1, 1, 1]}})"),
            "(loaded 1 objects of 1000 primitives)")
      << "the crack is one object, its bins its materials";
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
