#include "scene/isosurface.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <system_error>
#include <glm/geometric.hpp>

#include "scene/camera.h"
#include "scene/scalar_volume.h"
#include "formats/scene_file.h"
#include "util/json_reader.h"
#include "util/splitmix64.h"
#include "util/user_error.h"

namespace frameless {
namespace {

namespace fs = std::filesystem;

Isosurface distance_field(int samples, float isovalue) {
  VolumeRecipe recipe{.shape = VolumeShape::sphere_distance, .samples = samples};
  return Isosurface(generate_volume(recipe), glm::vec3(-1.0f), glm::vec3(1.0f), isovalue, Isosurface::Inside::below, 0);
}

glm::vec3 random_direction(SplitMix64& rng) {
  for (;;) {
    glm::vec3 v(2 * rng.uniform() - 1, 2 * rng.uniform() - 1, 2 * rng.uniform() - 1);
    float l = glm::length(v);
    if (l > 0.1f && l <= 1.0f) return v / l;
  }
}

TEST(Isosurface, TheSphereDistanceFieldGivesTheAnalyticSphere) {
  // |p| sampled on 65^3 over [-1, 1]^3: the trilinear interpolant's isosurface lies within
  // O(h^2) of the sphere; rays from outside toward random points hit it where the sphere is.
  const float radius = 0.6f;
  Isosurface iso = distance_field(65, radius);
  SplitMix64 rng(7);
  double worst_distance = 0, worst_normal = 0;
  for (int i = 0; i < 2000; ++i) {
    glm::vec3 from = 3.0f * random_direction(rng);
    glm::vec3 target = 0.3f * random_direction(rng);
    glm::vec3 d = glm::normalize(target - from);
    IsosurfaceHit hit;
    ASSERT_TRUE(iso.intersect(from, d, 0.0f, HUGE_VALF, radius, hit)) << "ray " << i;
    glm::vec3 p = from + hit.t * d;
    // The analytic first hit.
    float b = glm::dot(from, d), c = glm::dot(from, from) - radius * radius;
    float t_sphere = -b - std::sqrt(b * b - c);
    worst_distance = std::max(worst_distance, double(std::abs(hit.t - t_sphere)));
    worst_normal = std::max(worst_normal, 1.0 - double(glm::dot(hit.normal, glm::normalize(p))));
  }
  const float h = 2.0f / 64.0f;
  EXPECT_LT(worst_distance, 0.5 * h * h / radius + 1e-4) << "hits stray from the sphere";
  EXPECT_LT(worst_normal, 2e-3) << "normals point away from the radius (1 - cos)";
}

TEST(Isosurface, HitsLieOnTheInterpolantsIsosurfaceAndAreTheFirst) {
  // Marschner-Lobb on a coarse grid has many folds along a ray: every hit must be a root of the
  // interpolant, and no point of the ray before it may cross the isovalue.
  VolumeRecipe recipe;
  recipe.samples = 24;
  Isosurface iso(generate_volume(recipe), glm::vec3(-1.0f), glm::vec3(1.0f), 0.5f, Isosurface::Inside::above, 0);
  SplitMix64 rng(3);
  int hits = 0;
  for (int i = 0; i < 500; ++i) {
    glm::vec3 from = 3.0f * random_direction(rng);
    glm::vec3 d = glm::normalize(0.8f * random_direction(rng) - from);
    IsosurfaceHit hit;
    if (!iso.intersect(from, d, 0.0f, HUGE_VALF, 0.5f, hit)) continue;
    ++hits;
    EXPECT_NEAR(iso.value_at(from + hit.t * d), 0.5f, 2e-4f) << "ray " << i << " t " << hit.t;
    // March up to the hit in small steps: the sign must not change before it.
    float enter = 0.0f;
    for (int a = 0; a < 3; ++a) {
      float t0 = (-1.0f - from[a]) / d[a], t1 = (1.0f - from[a]) / d[a];
      enter = std::max(enter, std::min(t0, t1));
    }
    const float first = iso.value_at(from + (enter + 1e-4f) * d) - 0.5f;
    for (float t = enter + 1e-4f; t < hit.t - 2e-3f; t += 1e-3f)
      ASSERT_EQ(iso.value_at(from + t * d) - 0.5f > 0, first > 0) << "ray " << i << " crosses at " << t
                                                                    << " before its hit at " << hit.t;
  }
  EXPECT_GT(hits, 100);
}

TEST(Isosurface, MacrocellSkippingGivesTheSameImageAsEveryCell) {
  VolumeRecipe recipe;
  recipe.samples = 81;
  Isosurface iso(generate_volume(recipe), glm::vec3(-1.0f), glm::vec3(1.0f), 0.5f, Isosurface::Inside::above, 0);
  EXPECT_GE(iso.levels(), 2) << "81 samples make two levels of macrocells";
  Camera camera(CameraSpec{.eye = {2.2f, 2.6f, 3.0f}, .look_at = {0, 0, 0}, .fov_degrees = 40}, 96, 96);
  for (float isovalue : {0.2f, 0.5f, 0.8f}) {
    IsosurfaceStats& stats = thread_isosurface_stats();
    uint64_t visited_skipping = 0, visited_all = 0;
    int hits = 0;
    for (int y = 0; y < 96; ++y)
      for (int x = 0; x < 96; ++x) {
        Ray ray = camera.ray(float(x) + 0.5f, float(y) + 0.5f);
        IsosurfaceHit a, b;
        uint64_t before = stats.cells_visited;
        bool ha = iso.intersect(ray.origin, ray.direction, 0, HUGE_VALF, isovalue, a);
        visited_skipping += stats.cells_visited - before;
        before = stats.cells_visited;
        bool hb = iso.intersect(ray.origin, ray.direction, 0, HUGE_VALF, isovalue, b,
                                Isosurface::Traversal::every_cell);
        visited_all += stats.cells_visited - before;
        ASSERT_EQ(ha, hb) << "pixel " << x << "," << y << " isovalue " << isovalue;
        if (!ha) continue;
        ++hits;
        ASSERT_EQ(a.t, b.t) << "pixel " << x << "," << y;
        ASSERT_EQ(a.normal, b.normal) << "pixel " << x << "," << y;
      }
    EXPECT_GT(hits, 500) << "isovalue " << isovalue;
    EXPECT_LT(visited_skipping * 2, visited_all)
        << "isovalue " << isovalue << ": the macrocells skipped too little (" << visited_skipping << " of "
        << visited_all << " cells visited)";
  }
}

TEST(Isosurface, AnIsovalueOutsideTheValuesHitsNothing) {
  Isosurface iso = distance_field(17, 0.5f);
  IsosurfaceHit hit;
  EXPECT_FALSE(iso.intersect({0, 0, 5}, {0, 0, -1}, 0, HUGE_VALF, 2.0f, hit)) << "|p| <= sqrt(3) in the box";
  EXPECT_FALSE(iso.intersect({0, 0, 5}, {0, 0, -1}, 0, HUGE_VALF, NAN, hit));
  EXPECT_TRUE(iso.intersect({0, 0, 5}, {0, 0, -1}, 0, HUGE_VALF, 0.5f, hit));
  EXPECT_NEAR(hit.t, 4.5f, 1e-3f);
  EXPECT_GT(hit.normal.z, 0.99f) << "normals point out of the inside (below the value)";
  EXPECT_FALSE(iso.intersect({0, 0, 5}, {0, 0, -1}, 0, 4.4f, 0.5f, hit)) << "t_max ends before the surface";
  EXPECT_TRUE(iso.intersect({0, 0, 5}, {0, 0, -1}, 4.6f, HUGE_VALF, 0.5f, hit)) << "the far side";
  EXPECT_NEAR(hit.t, 5.5f, 1e-3f);
  EXPECT_LT(hit.normal.z, -0.99f) << "the far side's outside faces away";
}

Scene volume_scene(const std::string& object) {
  nlohmann::json doc = nlohmann::json::parse(R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
    "materials": {"m": {"type": "diffuse"}}, "lights": [{"type": "point", "position": [2, 3, 4]}]})");
  doc["objects"].push_back(nlohmann::json::parse(object));
  return load_scene_json(doc, "t.json", fs::temp_directory_path());
}

TEST(Isosurface, EachRayCarriesItsViewsIsovalue) {
  Scene scene = volume_scene(R"({"type": "volume", "generate": {"shape": "sphere_distance", "samples": 33},
                                 "isovalue": 0.5, "center": [0, 0, 0], "size": 2, "material": "m"})");
  ASSERT_EQ(scene.volumes().size(), 1u);
  SurfaceHit hit;
  ASSERT_TRUE(scene.intersect({{0, 0, 5}, {0, 0, -1}}, 0, HUGE_VALF, hit));
  EXPECT_NEAR(hit.t, 4.5f, 2e-3f) << "the scene's isovalue";
  SceneState state;
  state.isovalues[0] = 0.25f;
  ASSERT_TRUE(scene.intersect({{0, 0, 5}, {0, 0, -1}}, 0, HUGE_VALF, hit, state));
  EXPECT_NEAR(hit.t, 4.75f, 2e-3f) << "the state's isovalue";
  EXPECT_TRUE(scene.occluded({0, 0, 5}, {0, 0, -1}, 0, 4.6f, {})) << "0.5 blocks at 4.5";
  EXPECT_FALSE(scene.occluded({0, 0, 5}, {0, 0, -1}, 0, 4.6f, state)) << "0.25 only at 4.75";
}

std::string load_error(const std::string& object) {
  try {
    volume_scene(object);
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(Isosurface, SceneProblemsAreNamed) {
  EXPECT_NE(load_error(R"({"type": "volume", "generate": {"shape": "sphere_distance"}, "isovalue": 3, "material": "m"})")
                .find("/objects/0/isovalue: 3 is outside the volume's values"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "volume", "material": "m"})").find("exactly one of \"file\" and \"generate\""),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "volume", "generate": {"shape": "cube"}, "material": "m"})")
                .find("/objects/0/generate/shape"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "volume", "generate": {"shape": "sphere_distance", "samples": 1}, "material": "m"})")
                .find("/objects/0/generate/samples"),
            std::string::npos);
  EXPECT_NE(load_error(R"({"type": "volume", "file": "nothing.vol", "material": "m"})").find("NRRD"),
            std::string::npos);
}

// A folder of this process's own for the files the tests write, removed when the tests end.
struct TestFolder {
  fs::path path = fs::temp_directory_path() / ("frameless-volume-test-" + std::to_string(::getpid()));
  TestFolder() { fs::create_directories(path); }
  ~TestFolder() {
    std::error_code ignored;
    fs::remove_all(path, ignored);
  }
};

// Writes a file in the test folder and returns its path.
fs::path write_file(const std::string& name, const std::string& bytes) {
  static const TestFolder folder;
  std::ofstream(folder.path / name, std::ios::binary | std::ios::trunc) << bytes;
  return folder.path / name;
}

TEST(VolumeFile, NrrdWithAttachedBigEndianSamplesReadsBack) {
  std::string data;
  for (int i = 0; i < 2 * 3 * 2; ++i) {
    uint16_t v = uint16_t(1000 * i + 7);
    data.push_back(char(v >> 8));
    data.push_back(char(v & 0xff));
  }
  fs::path path = write_file("a.nrrd", "NRRD0004\n# a comment\ntype: ushort\ndimension: 3\nsizes: 2 3 2\n"
                                       "spacings: 1 1 2.5\nencoding: raw\nendian: big\nkey:=value\n\n" + data);
  ScalarVolume v = read_nrrd_volume(path.string(), {"t.json", "/objects/0/file"}, nullptr);
  ASSERT_EQ(v.size, glm::ivec3(2, 3, 2));
  EXPECT_EQ(v.at(0, 0, 0), 7.0f);
  EXPECT_EQ(v.at(1, 0, 0), 1007.0f);
  EXPECT_EQ(v.at(0, 1, 0), 2007.0f);
  EXPECT_EQ(v.at(1, 2, 1), 11007.0f);
  EXPECT_EQ(v.spacing, glm::vec3(1, 1, 2.5f));
  EXPECT_EQ(v.extent(), glm::vec3(1, 2, 2.5f));
}

TEST(VolumeFile, NrrdWithADetachedDataFileBesideIt) {
  std::string floats(8 * 4, '\0');
  for (int i = 0; i < 8; ++i) {
    float f = 0.5f * float(i);
    std::memcpy(floats.data() + 4 * i, &f, 4);
  }
  write_file("b.raw", floats);
  fs::path path = write_file("b.nhdr", "NRRD0005\ntype: float\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n"
                                       "endian: little\ndata file: b.raw\n");
  ScalarVolume v = read_nrrd_volume(path.string(), {"t.json", "/objects/0/file"}, nullptr);
  EXPECT_EQ(v.at(1, 1, 1), 3.5f);
  EXPECT_EQ(v.range(), glm::vec2(0.0f, 3.5f));
}

TEST(VolumeFile, RawSamplesOfEachType) {
  fs::path path = write_file("c.raw", std::string("\xff\xff\x01\x02\x03\x04\x05\x06\x07\x08", 10));
  RawVolumeLayout layout{.size = {2, 2, 2}, .type = SampleType::uint8, .header_bytes = 2};
  ScalarVolume v = read_raw_volume(path.string(), layout, {"t.json", "/objects/0/file"}, nullptr);
  EXPECT_EQ(v.at(0, 0, 0), 1.0f);
  EXPECT_EQ(v.at(1, 1, 1), 8.0f);
  layout.type = SampleType::int8;
  layout.header_bytes = 0;
  layout.size = {2, 5, 1};
  EXPECT_THROW(read_raw_volume(path.string(), layout, {"t.json", "/o"}, nullptr), UserError) << "an axis of 1";
  layout.size = {2, 5, 2};
  EXPECT_THROW(read_raw_volume(path.string(), layout, {"t.json", "/o"}, nullptr), UserError) << "20 bytes asked";
  layout.size = {5, 2, 1 + 1};
  layout.type = SampleType::uint16;
  try {
    read_raw_volume(path.string(), {.size = {2, 2, 2}, .type = SampleType::uint16}, {"t.json", "/o"}, nullptr);
    FAIL() << "8 uint16 samples need 16 bytes, not 10";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("holds 10 bytes"), std::string::npos) << e.what();
  }
}

TEST(VolumeFile, NrrdProblemsAreNamed) {
  const InputLocation where{"t.json", "/objects/0/file"};
  auto problem = [&](const std::string& header) {
    try {
      parse_nrrd_header(header, where);
    } catch (const UserError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const std::string ok = "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  EXPECT_EQ(problem("NRRD0004\n" + ok + "\n"), "(no error)");
  EXPECT_NE(problem("PNG\n").find("not a NRRD file"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\ntype: uchar\ndimension: 2\n\n").find("dimension 2"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\n" + ok + "encoding: gzip\n\n").find("encoding \"gzip\" is not supported"),
            std::string::npos);
  EXPECT_NE(problem("NRRD0004\n" + ok + "data file: ../../etc/passwd\n").find("one file name in the header's folder"),
            std::string::npos);
  EXPECT_NE(problem("NRRD0004\n" + ok + "data file: LIST\n").find("one file name"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\ntype: short\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n").find("need endian"),
            std::string::npos);
  EXPECT_NE(problem("NRRD0004\ntype: int\n\n").find("type \"int\" is not supported"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\n" + ok).find("no end"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\nsizes: 2 99999 2\n\n").find("99999 samples"), std::string::npos);
  EXPECT_NE(problem("NRRD0004\nnonsense\n\n").find("is not a field"), std::string::npos);
}

}  // namespace
}  // namespace frameless
