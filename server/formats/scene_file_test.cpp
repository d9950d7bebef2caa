#include "formats/scene_file.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "scene/scene_budget.h"
#include "scene/sphere_set.h"
#include "util/json_reader.h"

namespace frameless {
namespace {

namespace fs = std::filesystem;

const char* kMinimal = R"({
  "camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
  "materials": {"m": {"type": "diffuse"}},
  "objects": [{"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "m"}]
})";

Scene load_text(const std::string& text, const fs::path& base = fs::current_path()) {
  return load_scene_json(parse_json_text(text, "t.json"), "t.json", base);
}

// Applies a JSON merge patch to the minimal scene and returns the loader's error.
std::string error_with(const std::string& patch_json) {
  nlohmann::json doc = nlohmann::json::parse(kMinimal);
  doc.merge_patch(nlohmann::json::parse(patch_json));
  try {
    load_scene_json(doc, "t.json", fs::current_path());
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SceneFile, MinimalSceneLoads) {
  Scene s = load_text(kMinimal);
  EXPECT_EQ(s.object_count(), 1u);
  EXPECT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.name, "t");
  EXPECT_NEAR(s.bounds().diagonal(), std::sqrt(12.0f), 1e-5f);
}

TEST(SceneFile, BuiltinSceneLoads) {
  Scene s = load_builtin_scene();
  EXPECT_EQ(s.name, "default");
  EXPECT_GE(s.object_count(), 5u);
  EXPECT_FALSE(s.lights.empty());
  EXPECT_EQ(s.ambient.kind, shading::Ambient::Kind::hemispheres);
}

struct BadCase {
  const char* patch;
  const char* path;     // the JSON pointer the message must name
  const char* problem;  // part of the message
};

class SceneFileBadInput : public testing::TestWithParam<BadCase> {};

TEST_P(SceneFileBadInput, NamesThePathAndTheProblem) {
  std::string e = error_with(GetParam().patch);
  EXPECT_NE(e.find(std::string("t.json: ") + GetParam().path + ":"), std::string::npos) << e;
  EXPECT_NE(e.find(GetParam().problem), std::string::npos) << e;
}

INSTANTIATE_TEST_SUITE_P(
    Cases, SceneFileBadInput,
    testing::Values(
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,0,0], "radius": 0, "material": "m"}]})",
                "/objects/0/radius", "out of range"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,0,0], "radius": -1, "material": "m"}]})",
                "/objects/0/radius", "out of range"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,"x",0], "radius": 1, "material": "m"}]})",
                "/objects/0/center/1", "expected a number"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,0,0], "radius": 1, "material": "nope"}]})",
                "/objects/0/material", "unknown material \"nope\""},
        BadCase{R"({"objects": [{"type": "cone", "material": "m"}]})", "/objects/0/type", "unknown value \"cone\""},
        BadCase{R"({"objects": [{"type": "sphere", "centre": [0,0,0], "radius": 1, "material": "m"}]})",
                "/objects/0/centre", "did you mean \"center\""},
        BadCase{R"({"objects": []})", "/objects", "no objects"},
        BadCase{R"({"objects": {}})", "/objects", "expected an array"},
        BadCase{R"({"camera": {"fov": 0}})", "/camera/fov", "out of range"},
        BadCase{R"({"camera": {"fov": 180}})", "/camera/fov", "out of range"},
        BadCase{R"({"camera": {"up": [0, 0, 0]}})", "/camera/up", "zero vector"},
        BadCase{R"({"camera": {"up": [0, 0, -1]}})", "/camera/up", "parallel"},
        BadCase{R"({"camera": {"look_at": [0, 0, 5]}})", "/camera/look_at", "differ from eye"},
        BadCase{R"({"camera": {"eye": "here"}})", "/camera/eye", "expected an array of 3 numbers"},
        BadCase{R"({"camera": {"zoom": 2}})", "/camera/zoom", "unknown key"},
        BadCase{R"({"materials": {"m": {"type": "dielectric", "ior": 0}}})", "/materials/m/ior", "out of range"},
        BadCase{R"({"materials": {"m": {"type": "dielectric", "ior": -1.5}}})", "/materials/m/ior", "out of range"},
        BadCase{R"({"materials": {"m": {"type": "dielectric", "extinction": [0, -1, 0]}}})",
                "/materials/m/extinction/1", ">= 0"},
        BadCase{R"({"materials": {"m": {"type": "diffuse", "colour": [1, 1, 1]}}})", "/materials/m/colour",
                "did you mean \"color\""},
        BadCase{R"({"materials": {"m": {"type": "plastic"}}})", "/materials/m/type", "unknown value"},
        BadCase{R"({"lights": [{"type": "sphere", "position": [0, 1, 0], "radius": 0}]})", "/lights/0/radius",
                "out of range"},
        BadCase{R"({"lights": [{"type": "point", "position": [0, 1, 0], "color": [1, 1]}]})", "/lights/0/color",
                "3 numbers"},
        BadCase{R"({"ambient": {"type": "hemispheres", "a": [1,1,1], "b": [0,0,0], "axis": [0,0,0]}})",
                "/ambient/axis", "zero vector"},
        BadCase{R"({"ambient": {"type": "hemispheres", "a": [1,1,1], "b": [0,0,0], "form": "exact"}})",
                "/ambient/form", "unknown value"},
        BadCase{R"({"render": {"width": 0}})", "/render/width", "out of range"},
        BadCase{R"({"render": {"max_depth": 1.5}})", "/render/max_depth", "expected an integer"},
        BadCase{R"({"objects": [{"type": "mesh", "file": "missing.obj", "material": "m"}]})", "/objects/0/file",
                "does not exist"},
        BadCase{R"({"objects": [{"type": "box", "min": [0,0,0], "max": [1,0,1], "material": "m"}]})",
                "/objects/0/max/1", "max must exceed min"},
        BadCase{R"({"objects": [{"type": "plane", "point": [0,0,0], "normal": [0,0,0], "material": "m"}]})",
                "/objects/0/normal", "zero vector"},
        BadCase{R"({"objects": [{"type": "sphere_set", "material": "m"}]})", "/objects/0",
                "exactly one of \"file\" and \"generate\""},
        BadCase{R"({"shadows": {"method": "soft"}})", "/shadows/method", "unknown value"},
        BadCase{R"({"shadows": {"method": "hard", "rays": 8}})", "/shadows/rays", "only the beam method"},
        BadCase{R"({"shadows": {"method": "beam", "rays": 0}})", "/shadows/rays", "out of range"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,0,0], "radius": 1, "material": "m",
                                 "motion": {"type": "bounce", "floor": 0.5}}]})",
                "/objects/0/motion/floor", "below its floor"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,1,0], "radius": 1, "material": "m",
                                 "motion": {"type": "bounce", "floor": 0}}]})",
                "/objects/0/motion", "never leaves the floor"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,2,0], "radius": 1, "material": "m",
                                 "motion": {"type": "orbit", "floor": 0}}]})",
                "/objects/0/motion/type", "unknown value"},
        BadCase{R"({"objects": [{"type": "sphere", "center": [0,2,0], "radius": 1, "material": "m",
                                 "motion": {"type": "bounce", "floor": 0, "gravity": 0}}]})",
                "/objects/0/motion/gravity", "out of range"},
        BadCase{R"({"materials": {"m": {"type": "diffuse", "texture": "wood"}}})", "/materials/m/texture",
                "unknown texture \"wood\""},
        BadCase{R"({"textures": {"w": {"type": "wood"}}, "materials": {"m": {"type": "diffuse", "texture": "w",
                                                                      "color": [1, 0, 0]}}})",
                "/materials/m/color", "not both"},
        BadCase{R"({"textures": {"i": {"type": "image", "file": "missing.png"}}})", "/textures/i/file",
                "does not exist"},
        BadCase{R"({"textures": {"m": {"type": "marble", "octaves": 0}}})", "/textures/m/octaves", "out of range"},
        BadCase{R"({"textures": {"m": {"type": "bricks"}}})", "/textures/m/type", "unknown value"},
        BadCase{R"({"objects": [{"type": "bezier_patches", "file": "missing.bpt", "material": "m"}]})",
                "/objects/0/file", "does not exist"},
        BadCase{R"({"objects": [{"type": "nurbs", "generate": {"shape": "sphere", "radius": 1},
                                 "subdivision_depth": 9, "material": "m"}]})",
                "/objects/0/subdivision_depth", "out of range"},
        BadCase{R"({"objects": [{"type": "nurbs", "generate": {"shape": "sphere", "radius": 1}, "tessellate": 8,
                                 "subdivision_depth": 2, "material": "m"}]})",
                "/objects/0/tessellate", "no subdivision depth"},
        BadCase{R"({"objects": [{"type": "nurbs", "generate": {"shape": "torus", "major_radius": 1,
                                                                 "minor_radius": 2}, "material": "m"}]})",
                "/objects/0/generate/minor_radius", "out of range"},
        BadCase{R"({"objects": [{"type": "nurbs", "degree": [1, 1], "knots_u": [0, 0, 1, 1], "knots_v": [0, 0, 1, 1],
                                 "control_points": [[0,0,0], [1,0,0], [0,1,0]], "material": "m"}]})",
                "/objects/0/control_points", "needs 2 x 2 = 4 control points"},
        BadCase{R"({"objects": [{"type": "nurbs", "degree": [1, 1], "knots_u": [0, 1, 0, 1], "knots_v": [0, 0, 1, 1],
                                 "control_points": [[0,0,0], [1,0,0], [0,1,0], [1,1,0]], "material": "m"}]})",
                "/objects/0/knots_u", "must not decrease"},
        BadCase{R"({"objects": [{"type": "nurbs", "degree": [1, 1], "knots_u": [0, 0, 1, 1], "knots_v": [0, 0, 1, 1],
                                 "control_points": [[0,0,0], [1,0,0], [0,1,0], [1,1,0]], "weights": [1, 1, 0, 1],
                                 "material": "m"}]})",
                "/objects/0/weights/2", "out of range"},
        BadCase{R"({"objects": [{"type": "nurbs", "degree": [1, 1], "knots_u": [0, 0, 1, 1], "knots_v": [0, 0, 1, 1],
                                 "control_points": [[0,0,0], [1,0,0], [0,1,0], [1,1,0]], "weights": [1, 1, 1],
                                 "material": "m"}]})",
                "/objects/0/weights", "one weight per control point"},
        BadCase{R"({"scale": 2})", "/scale", "unknown key"}));

TEST(SceneFile, SplineSubdivisionIsBounded) {
  // A bilinear sheet of 32 x 32 patches: 4^8 leaves each would be 67 million.
  nlohmann::json sheet = {{"type", "nurbs"}, {"degree", {1, 1}}, {"material", "m"}, {"subdivision_depth", 8}};
  std::vector<double> knots = {0};
  for (int i = 0; i <= 32; ++i) knots.push_back(i);
  knots.push_back(32);
  sheet["knots_u"] = sheet["knots_v"] = knots;
  for (int j = 0; j <= 32; ++j)
    for (int i = 0; i <= 32; ++i) sheet["control_points"].push_back({i, j, 0});
  std::string e = error_with(nlohmann::json({{"objects", {sheet}}}).dump());
  EXPECT_NE(e.find("t.json: /objects/0/subdivision_depth: 1024 patches x 4^8 leaves exceeds 4 million"),
            std::string::npos) << e;
  sheet["subdivision_depth"] = 2;
  EXPECT_EQ(error_with(nlohmann::json({{"objects", {sheet}}}).dump()), "(no error)");
}

TEST(SceneFile, HugeNumbersAreErrorsWithTheirPath) {
  std::string text = kMinimal;
  text.replace(text.find("\"radius\": 1"), 11, "\"radius\": 1e999");
  try {
    load_text(text);
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("/objects/0/radius: invalid JSON: number overflow"), std::string::npos)
        << e.what();
  }
}

TEST(SceneFile, MissingFileIsAUserError) {
  try {
    load_scene_file("/nonexistent/dir/scene.json");
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/scene.json: does not exist"), std::string::npos) << e.what();
  }
}

class TempDir {
 public:
  TempDir() : path_(fs::temp_directory_path() / ("frameless_test_" + std::to_string(::getpid()))) {
    fs::create_directories(path_);
  }
  ~TempDir() { fs::remove_all(path_); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

TEST(SceneFile, MeshesLoadRelativeToTheSceneAndUnloadableOnesAreErrors) {
  TempDir dir;
  std::ofstream(dir.path() / "tet.obj") << "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";
  std::ofstream(dir.path() / "junk.obj") << "this is not an obj file\n";
  std::string scene = R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "materials": {"m": {"type": "diffuse"}},
    "objects": [{"type": "mesh", "file": "tet.obj", "material": "m",
                 "transform": {"translate": [1, 2, 3], "scale": 2}}]})";
  Scene s = load_text(scene, dir.path());
  EXPECT_EQ(s.primitive_count(), 4u);
  EXPECT_NEAR(s.bounds().lower.x, 1.0f, 1e-6f);
  EXPECT_NEAR(s.bounds().upper.z, 5.0f, 1e-6f);

  std::string junk = scene;
  junk.replace(junk.find("tet.obj"), 7, "junk.obj");
  try {
    load_text(junk, dir.path());
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("t.json: /objects/0/file: "), std::string::npos) << e.what();
  }
}

TEST(SceneFile, SphereSetsFromFilesAndGenerators) {
  TempDir dir;
  std::vector<glm::vec4> spheres = generate_sphere_set({.count = 500, .seed = 7});
  EXPECT_EQ(spheres, generate_sphere_set({.count = 500, .seed = 7})) << "the same seed gives the same spheres";
  EXPECT_NE(spheres, generate_sphere_set({.count = 500, .seed = 8}));
  write_sphere_set((dir.path() / "s.spheres").string(), spheres);
  EXPECT_EQ(read_sphere_set((dir.path() / "s.spheres").string(), "t.json", "/x"), spheres);

  std::string scene = R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "materials": {"m": {"type": "diffuse"}},
    "objects": [{"type": "sphere_set", "file": "s.spheres", "material": "m"},
                {"type": "sphere_set", "generate": {"count": 100, "seed": 3, "min": [-1,-1,-1], "max": [1,1,1],
                                                    "radius": [0.01, 0.02]}, "material": "m"}]})";
  Scene s = load_text(scene, dir.path());
  EXPECT_EQ(s.primitive_count(), 600u);

  // A truncated file is refused with its location.
  fs::resize_file(dir.path() / "s.spheres", 16 + 16 * 10 + 3);
  try {
    load_text(scene, dir.path());
    FAIL() << "no error";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("t.json: /objects/0/file: "), std::string::npos) << e.what();
  }
}

TEST(SceneFile, LightsAreBounded) {
  nlohmann::json lights = nlohmann::json::array();
  for (size_t i = 0; i < kMaxLights; ++i) lights.push_back({{"type", "point"}, {"position", {0, 5, float(i)}}});
  EXPECT_EQ(error_with(nlohmann::json({{"lights", lights}}).dump()), "(no error)");
  lights.push_back(lights[0]);
  EXPECT_EQ(error_with(nlohmann::json({{"lights", lights}}).dump()), "t.json: /lights: 65 lights: at most 64");
}

// Each soft light of the approximate method builds levels of boxes over every occluder: charged
// to the budget before they are built, per soft light (point lights build none).
TEST(SceneFile, ApproximateSoftShadowsAreChargedPerSoftLight) {
  const size_t limit = SceneBudget::default_limit();
  SceneBudget::set_default_limit(size_t(8) << 20);  // 8 MiB: 10,000 spheres take 0.6 of it
  auto scene = [](const char* method, int soft, int point) {
    nlohmann::json lights = nlohmann::json::array();
    for (int i = 0; i < soft; ++i) lights.push_back({{"type", "sphere"}, {"position", {i, 5, 0}}, {"radius", 0.2}});
    for (int i = 0; i < point; ++i) lights.push_back({{"type", "point"}, {"position", {i, 5, 1}}});
    return nlohmann::json({{"shadows", {{"method", method}}},
                           {"lights", lights},
                           {"objects", {{{"type", "sphere_set"},
                                         {"generate", {{"count", 10000}, {"seed", 3}, {"min", {-1, -1, -1}},
                                                       {"max", {1, 1, 1}}, {"radius", {0.01, 0.02}}}},
                                         {"material", "m"}}}}})
        .dump();
  };
  // 10,000 spheres x 512 bytes a soft light: one fits beside the spheres, two do not.
  EXPECT_EQ(error_with(scene("approximate", 1, 3)), "(no error)");
  const std::string e = error_with(scene("approximate", 2, 0));
  EXPECT_NE(e.find("t.json: /shadows: approximate soft shadows of 10000 spheres toward 2 soft lights (20000 x 512 bytes) "
                   "exceed the scene budget of 8 MiB"),
            std::string::npos)
      << e;
  EXPECT_EQ(error_with(scene("approximate", 0, 8)), "(no error)") << "point lights build no levels";
  EXPECT_EQ(error_with(scene("hard", 8, 0)), "(no error)") << "other methods build no levels";
  SceneBudget::set_default_limit(limit);
}

TEST(SceneFile, EveryShippedSceneLoads) {
  int count = 0;
  for (const auto& entry : fs::directory_iterator(fs::path(FRAMELESS_SOURCE_DIR) / "scenes")) {
    if (entry.path().extension() != ".json") continue;
    SCOPED_TRACE(entry.path().string());
    // Scenes of the shared models (the teapot) need ../shared/data, which not every machine has.
    std::ifstream text(entry.path());
    std::string content((std::istreambuf_iterator<char>(text)), std::istreambuf_iterator<char>());
    if (content.find("shared/data/") != std::string::npos &&
        !fs::exists(fs::path(FRAMELESS_SOURCE_DIR) / ".." / "shared" / "data")) {
      std::cout << "skipped " << entry.path() << ": ../shared/data is absent\n";
      continue;
    }
    Scene s = load_scene_file(entry.path().string());
    EXPECT_GT(s.object_count(), 0u);
    ++count;
  }
  EXPECT_GE(count, 3);
}

}  // namespace
}  // namespace frameless
