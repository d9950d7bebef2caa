#include "formats/model_file.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/geometric.hpp>
#include <glm/gtc/constants.hpp>
#include <glm/trigonometric.hpp>
#include <nlohmann/json.hpp>

#include "formats/model_materials.h"
#include "formats/scene_file.h"
#include "image/image.h"
#include "scene/emitter_light.h"
#include "scene/scene_budget.h"
#include "util/json_reader.h"

namespace frameless {
namespace {

namespace fs = std::filesystem;

const fs::path kCornell = fs::path(FRAMELESS_SOURCE_DIR) / ".." / "shared" / "data" / "cornell_box";

// A folder of its own per test, removed after.
struct Folder {
  fs::path path;
  explicit Folder(const std::string& name) : path(fs::temp_directory_path() / ("frameless_model_test_" + name)) {
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~Folder() { if (!getenv("KEEP")) fs::remove_all(path); }
  fs::path write(const std::string& file, const std::string& bytes) const {
    std::ofstream(path / file, std::ios::binary) << bytes;
    return path / file;
  }
};

template <class T>
void append(std::string& out, const std::vector<T>& v) {
  out.append(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

// A glTF 2.0 file written here, from the spec (no exporter): one mesh of two primitives (two
// triangles, two materials) in "tri.bin", and the nodes, cameras and lights each test gives.
struct Gltf {
  nlohmann::json doc;
  std::string bin;

  Gltf() {
    // Primitive 0: (0,0,0) (1,0,0) (0,1,0); primitive 1 the same moved +z 1. UVs per vertex.
    const std::vector<float> positions = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 0, 1, 0, 1, 1};
    const std::vector<float> uvs = {0, 0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1};
    const std::vector<uint16_t> indices = {0, 1, 2, 0, 1, 2};
    append(bin, positions);
    append(bin, uvs);
    append(bin, indices);
    doc = {{"asset", {{"version", "2.0"}}},
           {"scene", 0},
           {"scenes", {{{"nodes", nlohmann::json::array()}}}},
           {"nodes", nlohmann::json::array()},
           {"buffers", {{{"uri", "tri.bin"}, {"byteLength", bin.size()}}}},
           {"bufferViews",
            {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 72}},
             {{"buffer", 0}, {"byteOffset", 72}, {"byteLength", 48}},
             {{"buffer", 0}, {"byteOffset", 120}, {"byteLength", 12}}}},
           {"accessors",
            {{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
              {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
             {{"bufferView", 0}, {"byteOffset", 36}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"},
              {"min", {0, 0, 1}}, {"max", {1, 1, 1}}},
             {{"bufferView", 1}, {"componentType", 5126}, {"count", 3}, {"type", "VEC2"}},
             {{"bufferView", 1}, {"byteOffset", 24}, {"componentType", 5126}, {"count", 3}, {"type", "VEC2"}},
             {{"bufferView", 2}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}},
             {{"bufferView", 2}, {"byteOffset", 6}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}}},
           {"meshes",
            {{{"primitives",
               {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 2}}}, {"indices", 4}, {"material", 0}},
                {{"attributes", {{"POSITION", 1}, {"TEXCOORD_0", 3}}}, {"indices", 5}, {"material", 1}}}}}}},
           {"materials",
            {{{"name", "red"}, {"pbrMetallicRoughness", {{"baseColorFactor", {0.8, 0.1, 0.1, 1.0}}, {"metallicFactor", 0.0}}}},
             {{"name", "gold"},
              {"pbrMetallicRoughness",
               {{"baseColorFactor", {1.0, 0.8, 0.3, 1.0}}, {"metallicFactor", 1.0}, {"roughnessFactor", 0.5}}}}}}};
  }
  int node(nlohmann::json n, bool root = true) {
    doc["nodes"].push_back(std::move(n));
    const int index = int(doc["nodes"].size()) - 1;
    if (root) doc["scenes"][0]["nodes"].push_back(index);
    return index;
  }
  fs::path write(const Folder& f, const std::string& name = "model.gltf") const {
    f.write("tri.bin", bin);
    return f.write(name, doc.dump());
  }
};

AuthoredMaterial mtl(glm::vec3 kd, glm::vec3 ks, float ns, int illum) {
  AuthoredMaterial m;
  m.diffuse = kd, m.specular = ks, m.shininess = ns, m.illum = illum;
  return m;
}

TEST(ModelMaterials, EachRowOfTheTable) {
  {  // emission first, whatever else: seen clamped
    AuthoredMaterial m = mtl({0.78f, 0.78f, 0.78f}, {0, 0, 0}, 10, 2);
    m.emission = {17, 12, 0.5f};
    const shading::Material material = project_material(m);
    auto* e = std::get_if<shading::Emissive>(&material);
    ASSERT_TRUE(e) << shading::to_string(material);
    EXPECT_EQ(e->color, glm::vec3(1, 1, 0.5f));
  }
  {  // MTL illum 7 (the Cornell Sphere's glass): a dielectric of its Ni
    AuthoredMaterial m = mtl({0.01f, 0.01f, 0.01f}, {0.3f, 0.3f, 0.3f}, 200, 7);
    m.ior = 2.5f;
    auto material = project_material(m);
    ASSERT_TRUE(std::holds_alternative<shading::Dielectric>(material)) << shading::to_string(material);
    EXPECT_EQ(std::get<shading::Dielectric>(material).ior, 2.5f);
  }
  {  // MTL d < 1: a dielectric too
    AuthoredMaterial m = mtl({0.5f, 0.5f, 0.5f}, {0, 0, 0}, 10, 2);
    m.opacity = 0.4f;
    EXPECT_TRUE(std::holds_alternative<shading::Dielectric>(project_material(m)));
  }
  {  // MTL illum 5 with Ks over Kd (the Cornell Sphere's mirror): a metal of Ks, exponent Ns
    auto material = project_material(mtl({0.01f, 0.01f, 0.01f}, {0.95f, 0.95f, 0.95f}, 1000, 5));
    ASSERT_TRUE(std::holds_alternative<shading::Metal>(material)) << shading::to_string(material);
    EXPECT_EQ(std::get<shading::Metal>(material).color, glm::vec3(0.95f));
    EXPECT_EQ(std::get<shading::Metal>(material).phong_exponent, 1000.0f);
  }
  {  // MTL with a highlight: polished Kd, exponent Ns
    AuthoredMaterial m = mtl({0.6f, 0.2f, 0.2f}, {0.5f, 0.5f, 0.5f}, 50, 2);
    m.texture = 3;
    auto material = project_material(m);
    ASSERT_TRUE(std::holds_alternative<shading::Polished>(material)) << shading::to_string(material);
    EXPECT_EQ(std::get<shading::Polished>(material).color, glm::vec3(0.6f, 0.2f, 0.2f));
    EXPECT_EQ(std::get<shading::Polished>(material).phong_exponent, 50.0f);
    EXPECT_EQ(std::get<shading::Polished>(material).texture, 3) << "map_Kd goes with it";
  }
  {  // MTL matte (the Cornell walls): diffuse Kd
    auto material = project_material(mtl({0.63f, 0.065f, 0.05f}, {0, 0, 0}, 10, 2));
    ASSERT_TRUE(std::holds_alternative<shading::Diffuse>(material)) << shading::to_string(material);
    EXPECT_EQ(std::get<shading::Diffuse>(material).color, glm::vec3(0.63f, 0.065f, 0.05f));
  }
  AuthoredMaterial g;
  g.gltf = true;
  g.diffuse = {0.9f, 0.7f, 0.2f};
  {  // glTF transmission: a dielectric of its ior
    AuthoredMaterial m = g;
    m.transmission = 1.0f, m.ior = 1.33f;
    auto material = project_material(m);
    ASSERT_TRUE(std::holds_alternative<shading::Dielectric>(material));
    EXPECT_EQ(std::get<shading::Dielectric>(material).ior, 1.33f);
  }
  {  // glTF metallic: a metal of the base colour, its exponent from the roughness
    AuthoredMaterial m = g;
    m.metallic = 1.0f, m.roughness = 0.5f, m.texture = 1;
    auto material = project_material(m);
    ASSERT_TRUE(std::holds_alternative<shading::Metal>(material));
    EXPECT_EQ(std::get<shading::Metal>(material).color, g.diffuse);
    EXPECT_FLOAT_EQ(std::get<shading::Metal>(material).phong_exponent, 30.0f) << "2 / (0.5^2)^2 - 2";
    EXPECT_EQ(std::get<shading::Metal>(material).texture, 1);
  }
  {  // glTF smooth dielectric: polished; rough: diffuse
    AuthoredMaterial m = g;
    m.roughness = 0.2f;
    EXPECT_TRUE(std::holds_alternative<shading::Polished>(project_material(m)));
    m.roughness = 0.8f;
    EXPECT_TRUE(std::holds_alternative<shading::Diffuse>(project_material(m)));
  }
  EXPECT_EQ(phong_exponent_of_roughness(0.0f), 10000.0f) << "clamped";
  EXPECT_EQ(phong_exponent_of_roughness(1.0f), 1.0f) << "2 / 1 - 2 = 0, clamped to 1";
}

TEST(ModelFile, TheCornellBoxHasItsOwnMaterialsAndItsCeilingIsItsLight) {
  const fs::path obj = kCornell / "CornellBox-Original.obj";
  if (!fs::exists(obj)) GTEST_SKIP() << "skipped: " << obj << " is absent (../shared/data)";
  Model model = load_model_file(obj.string(), "test", "");
  auto find = [&](const std::string& name) -> const AuthoredMaterial* {
    for (const AuthoredMaterial& m : model.materials)
      if (m.name == name) return &m;
    return nullptr;
  };
  for (const char* name : {"leftWall", "rightWall", "floor", "ceiling", "backWall", "shortBox", "tallBox", "light"})
    ASSERT_TRUE(find(name)) << name;
  EXPECT_EQ(find("leftWall")->diffuse, glm::vec3(0.63f, 0.065f, 0.05f));
  EXPECT_EQ(find("rightWall")->diffuse, glm::vec3(0.14f, 0.45f, 0.091f));
  EXPECT_EQ(find("light")->emission, glm::vec3(17, 12, 4));
  EXPECT_EQ(find("leftWall")->illum, 2);
  // Per-face materials: every part has one, and every named material is worn.
  for (const char* name : {"leftWall", "rightWall", "light"}) {
    const auto index = uint32_t(find(name) - model.materials.data());
    EXPECT_TRUE(std::ranges::any_of(model.parts, [&](const ModelPart& p) { return p.material == index; })) << name;
  }
  EXPECT_TRUE(model.cameras.empty() && model.lights.empty());

  Scene scene = load_scene_file(obj.string());
  ASSERT_EQ(scene.lights.size(), 1u) << "the ceiling light, and no default light";
  const Light& light = scene.lights[0];
  ASSERT_TRUE(light.emitter);
  EXPECT_NEAR(light.color.x, 1.0f, 1e-6f);
  EXPECT_NEAR(light.color.y, 12.0f / 17.0f, 1e-6f);
  EXPECT_NEAR(light.color.z, 4.0f / 17.0f, 1e-6f);
  EXPECT_GT(light.position.y, 1.9f) << "on the ceiling";
  EXPECT_GT(light.radius, 0.1f) << "soft: the radius of a disc of the light's area";
  EXPECT_TRUE(scene.notes.empty()) << scene.notes.front();
  EXPECT_EQ(scene.shadows.method, ShadowMethod::beam);
  // The framing camera looks down -z at the box's centre.
  EXPECT_NEAR(scene.camera.look_at.y, 0.5f * (scene.bounds().lower.y + scene.bounds().upper.y), 1e-4f);
  EXPECT_GT(scene.camera.eye.z, scene.bounds().upper.z);
}

TEST(ModelFile, NodesTransformsInstancesAndCamerasAsTheFileSays) {
  Folder f("graph");
  Gltf g;
  // parent: translate +x 1; its child scales by 2 and holds the mesh. A second node instances
  // the same mesh at z -3.
  const int child = g.node({{"name", "child"}, {"scale", {2, 2, 2}}, {"mesh", 0}}, false);
  g.node({{"name", "parent"}, {"translation", {1, 0, 0}}, {"children", {child}}});
  g.node({{"name", "other"}, {"translation", {0, 0, -3}}, {"mesh", 0}});
  // Two cameras: cam_a at z 10 looking down -z; cam_b at x 5 turned 90 degrees about y (its -z
  // becomes -x).
  g.doc["cameras"] = {{{"type", "perspective"}, {"name", "a"},
                       {"perspective", {{"yfov", 0.8}, {"aspectRatio", 1.5}, {"znear", 0.1}}}},
                      {{"type", "perspective"}, {"name", "b"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.1}}}}};
  const float s = std::sqrt(0.5f);
  g.node({{"name", "cam_a"}, {"translation", {0, 0, 10}}, {"camera", 0}});
  g.node({{"name", "cam_b"}, {"translation", {5, 0, 0}}, {"rotation", {0, s, 0, s}}, {"camera", 1}});
  const fs::path file = g.write(f);
  Model model = load_model_file(file.string(), "test", "");

  ASSERT_EQ(model.parts.size(), 4u) << "two primitives in each of two instances";
  auto part_at = [&](const std::string& node, uint32_t material) -> const TriangleMesh* {
    for (const ModelPart& p : model.parts)
      if (p.node == node && p.material == material) return &p.mesh;
    return nullptr;
  };
  const TriangleMesh* scaled = part_at("child", 0);
  ASSERT_TRUE(scaled);
  // (0,0,0) (1,0,0) (0,1,0) scaled by 2, then moved +x 1.
  EXPECT_EQ(scaled->vertices, (std::vector<glm::vec3>{{1, 0, 0}, {3, 0, 0}, {1, 2, 0}}));
  const TriangleMesh* raised = part_at("child", 1);
  ASSERT_TRUE(raised);
  EXPECT_EQ(raised->vertices[0], glm::vec3(1, 0, 2)) << "(0,0,1) scaled and moved";
  const TriangleMesh* instance = part_at("other", 0);
  ASSERT_TRUE(instance);
  EXPECT_EQ(instance->vertices, (std::vector<glm::vec3>{{0, 0, -3}, {1, 0, -3}, {0, 1, -3}}));
  EXPECT_EQ(scaled->uvs.size(), 3u) << "texture coordinates kept";
  EXPECT_TRUE(scaled->normals.empty()) << "no normals in the file: flat, as glTF asks";

  ASSERT_EQ(model.cameras.size(), 2u);
  const ModelCamera* a = model.cameras[0].spec.eye.z > 5 ? &model.cameras[0] : &model.cameras[1];
  const ModelCamera* b = a == &model.cameras[0] ? &model.cameras[1] : &model.cameras[0];
  EXPECT_NEAR(glm::length(a->spec.eye - glm::vec3(0, 0, 10)), 0.0f, 1e-5f);
  const glm::vec3 a_forward = glm::normalize(a->spec.look_at - a->spec.eye);
  EXPECT_NEAR(glm::length(a_forward - glm::vec3(0, 0, -1)), 0.0f, 1e-5f);
  EXPECT_NEAR(a->spec.fov_degrees, glm::degrees(0.8f), 0.01f) << "yfov, vertical, whole";
  EXPECT_NEAR(glm::length(b->spec.eye - glm::vec3(5, 0, 0)), 0.0f, 1e-5f);
  const glm::vec3 b_forward = glm::normalize(b->spec.look_at - b->spec.eye);
  EXPECT_NEAR(glm::length(b_forward - glm::vec3(-1, 0, 0)), 0.0f, 1e-5f) << b_forward.x << " " << b_forward.z;
  EXPECT_NEAR(glm::length(b->spec.up - glm::vec3(0, 1, 0)), 0.0f, 1e-5f);

  // As a scene: the first camera by default, another by index or name; materials as authored.
  Scene scene = load_scene_file(file.string());
  EXPECT_EQ(scene.camera.eye, model.cameras[0].spec.eye);
  ASSERT_EQ(scene.materials.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<shading::Diffuse>(scene.materials[0])) << shading::to_string(scene.materials[0]);
  EXPECT_TRUE(std::holds_alternative<shading::Metal>(scene.materials[1])) << shading::to_string(scene.materials[1]);
  ASSERT_EQ(scene.notes.size(), 1u);
  EXPECT_NE(scene.notes[0].find("no lights"), std::string::npos) << scene.notes[0];
  ASSERT_EQ(scene.lights.size(), 1u) << "the default light";
  for (const nlohmann::json& camera : {nlohmann::json(1), nlohmann::json(model.cameras[1].name)}) {
    nlohmann::json doc = {{"camera", camera}, {"objects", {{{"type", "model"}, {"file", "model.gltf"}}}}};
    Scene chosen = load_scene_json(doc, "t.json", f.path);
    EXPECT_EQ(chosen.camera.eye, model.cameras[1].spec.eye) << camera;
  }
  nlohmann::json bad = {{"camera", 7}, {"objects", {{{"type", "model"}, {"file", "model.gltf"}}}}};
  try {
    load_scene_json(bad, "t.json", f.path);
    ADD_FAILURE() << "camera 7 of 2 loaded";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("t.json: /camera: no model camera 7"), std::string::npos) << e.what();
  }
}

TEST(ModelFile, PunctualLightsFromTheFile) {
  Folder f("lights");
  Gltf g;
  g.node({{"name", "thing"}, {"mesh", 0}});
  g.doc["extensionsUsed"] = {"KHR_lights_punctual"};
  g.doc["extensions"] = {{"KHR_lights_punctual",
                          {{"lights",
                            {{{"name", "lamp"}, {"type", "point"}, {"color", {1.0, 0.5, 0.25}}, {"intensity", 10.0}},
                             {{"name", "sun"}, {"type", "directional"}, {"intensity", 2.0}}}}}}};
  g.node({{"name", "lamp_node"}, {"translation", {0, 5, 0}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  g.node({{"name", "sun_node"}, {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  Scene scene = load_scene_file(g.write(f).string());
  ASSERT_EQ(scene.lights.size(), 2u);
  const Light* lamp = scene.lights[0].position.y > 4.0f && scene.lights[0].position.y < 6.0f ? &scene.lights[0]
                                                                                             : &scene.lights[1];
  const Light* sun = lamp == &scene.lights[0] ? &scene.lights[1] : &scene.lights[0];
  EXPECT_NEAR(glm::length(lamp->position - glm::vec3(0, 5, 0)), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(lamp->color - glm::vec3(1, 0.5f, 0.25f)), 0.0f, 1e-5f) << "the hue, largest channel 1";
  EXPECT_EQ(lamp->radius, 0.0f);
  // The sun shines down -z (glTF's default direction): a point far along +z.
  EXPECT_GT(sun->position.z, 50.0f);
  EXPECT_TRUE(std::ranges::any_of(scene.notes, [](const std::string& n) { return n.find("directional") != n.npos; }));
}

TEST(ModelFile, ATextureBesideTheModelOrMissingOrTooBig) {
  Folder f("texture");
  Image checker(4, 2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) checker.at(x, y) = glm::vec3(float(x) / 3.0f, float(y), 0.5f);
  write_image(checker, (f.path / "checker.png").string());
  Gltf g;
  g.node({{"name", "thing"}, {"mesh", 0}});
  g.doc["images"] = {{{"uri", "checker.png"}}};
  g.doc["textures"] = {{{"source", 0}}};
  g.doc["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"] = {{"index", 0}};
  const fs::path file = g.write(f);
  {
    Scene scene = load_scene_file(file.string());
    ASSERT_EQ(scene.textures.size(), 1u);
    const auto& image = std::get<shading::ImageTexture>(scene.textures[0]);
    EXPECT_EQ(image.width(), 4);
    EXPECT_EQ(image.height(), 2);
    EXPECT_EQ(std::get<shading::Diffuse>(scene.materials[0]).texture, 0);
    EXPECT_EQ(std::get<shading::Metal>(scene.materials[1]).texture, -1);
  }
  {  // Too big for the budget: the scene's error, naming the texture.
    const size_t before = SceneBudget::default_limit();
    SceneBudget::set_default_limit(SceneBudget::kBytesPerTriangle * 2 + SceneBudget::kBytesPerTexel * 7);
    try {
      load_scene_file(file.string());
      ADD_FAILURE() << "an 8-texel texture loaded in a 7-texel budget";
    } catch (const UserError& e) {
      EXPECT_NE(std::string(e.what()).find("texture \"checker.png\", a 4x2 image"), std::string::npos) << e.what();
      EXPECT_EQ(e.where().file, file.string());
    }
    SceneBudget::set_default_limit(before);
  }
  {  // Missing: a note, and the material's flat colour.
    fs::remove(f.path / "checker.png");
    Scene scene = load_scene_file(file.string());
    EXPECT_TRUE(scene.textures.empty());
    EXPECT_EQ(std::get<shading::Diffuse>(scene.materials[0]).texture, -1);
    EXPECT_EQ(std::get<shading::Diffuse>(scene.materials[0]).color, glm::vec3(0.8f, 0.1f, 0.1f));
    EXPECT_TRUE(std::ranges::any_of(scene.notes, [](const std::string& n) { return n.find("checker.png") != n.npos; }));
  }
  {  // Outside the model's folder: never read, a note.
    g.doc["images"][0]["uri"] = "../../etc/hostname";
    Scene scene = load_scene_file(g.write(f).string());
    EXPECT_TRUE(scene.textures.empty());
    EXPECT_TRUE(std::ranges::any_of(scene.notes, [](const std::string& n) { return n.find("outside") != n.npos; }))
        << (scene.notes.empty() ? "no notes" : scene.notes.front());
  }
}

TEST(ModelFile, MaterialsOverriddenByNameInASceneFile) {
  Folder f("override");
  Gltf g;
  g.node({{"name", "thing"}, {"mesh", 0}});
  g.write(f);
  nlohmann::json doc = {{"camera", {{"eye", {0, 0, 5}}, {"look_at", {0, 0, 0}}}},
                        {"materials", {{"mine", {{"type", "dielectric"}, {"ior", 1.7}}}}},
                        {"objects", {{{"type", "model"}, {"file", "model.gltf"}, {"materials", {{"gold", "mine"}}}}}}};
  Scene scene = load_scene_json(doc, "t.json", f.path);
  // The scene's own material first, then the model's red; gold is the scene's.
  ASSERT_EQ(scene.materials.size(), 2u);
  EXPECT_TRUE(std::holds_alternative<shading::Dielectric>(scene.materials[0]));
  EXPECT_TRUE(std::holds_alternative<shading::Diffuse>(scene.materials[1]));
  doc["objects"][0]["materials"] = {{"silver", "mine"}};
  try {
    load_scene_json(doc, "t.json", f.path);
    ADD_FAILURE() << "an override of a material the model lacks loaded";
  } catch (const UserError& e) {
    EXPECT_NE(std::string(e.what()).find("/objects/0/materials/silver: the model has no material \"silver\" (its "
                                         "materials: \"red\", \"gold\")"),
              std::string::npos)
        << e.what();
  }
}

std::string error_of(const fs::path& file) {
  try {
    load_scene_file(file.string());
  } catch (const UserError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(ModelFile, BadFilesAreOneLineNamingTheFile) {
  Folder f("bad");
  Gltf g;
  g.node({{"name", "thing"}, {"mesh", 0}});
  const std::string good = g.doc.dump();
  // A truncated file.
  const fs::path truncated = f.write("cut.gltf", good.substr(0, good.size() / 2));
  EXPECT_NE(error_of(truncated).find(truncated.string() + ": cannot load model"), std::string::npos)
      << error_of(truncated);
  // A truncated GLB: the header says more than there is.
  std::string glb = "glTF";
  const uint32_t version = 2, length = 4096;
  glb.append(reinterpret_cast<const char*>(&version), 4).append(reinterpret_cast<const char*>(&length), 4);
  glb += std::string(20, '\0');
  const fs::path cut_glb = f.write("cut.glb", glb);
  EXPECT_NE(error_of(cut_glb).find(cut_glb.string() + ": cannot load model"), std::string::npos) << error_of(cut_glb);
  // No triangles: a camera alone.
  Gltf empty;
  empty.doc["cameras"] = {{{"type", "perspective"}, {"perspective", {{"yfov", 0.8}, {"znear", 0.1}}}}};
  empty.node({{"name", "cam"}, {"camera", 0}});
  const fs::path nothing = empty.write(f, "nothing.gltf");
  EXPECT_NE(error_of(nothing).find("holds no triangles"), std::string::npos) << error_of(nothing);
  // Not a model at all, by its name.
  const fs::path text = f.write("notes.txt", "hello");
  EXPECT_NE(error_of(text).find("(no error)"), 0u);
  // A missing file.
  EXPECT_NE(error_of(f.path / "absent.glb").find("absent.glb"), std::string::npos);
}

TEST(EmitterSurface, PointsLieOnItsTrianglesByArea) {
  EmitterSurface s;
  TriangleMesh quad;
  // A 2 x 1 quad at y = 3 as two triangles, and a degenerate one that must never be chosen.
  quad.vertices = {{0, 3, 0}, {2, 3, 0}, {2, 3, 1}, {0, 3, 1}, {5, 5, 5}};
  quad.triangles = {{0, 1, 2}, {0, 2, 3}, {4, 4, 4}};
  s.add(quad);
  EXPECT_FLOAT_EQ(s.area(), 2.0f);
  EXPECT_EQ(s.triangle_count(), 2u);
  const glm::vec3 c = s.centre_point();
  EXPECT_EQ(c.y, 3.0f);
  for (glm::vec3 p : s.spread_points(64)) {
    EXPECT_EQ(p.y, 3.0f);
    EXPECT_TRUE(p.x >= 0 && p.x <= 2 && p.z >= 0 && p.z <= 1) << p.x << " " << p.z;
  }
  // Uniform by area: as many of 4096 points in each half of the quad (x < 1, x > 1) within 5%.
  int left = 0;
  const auto points = s.spread_points(4096);
  for (glm::vec3 p : points) left += p.x < 1.0f;
  EXPECT_NEAR(double(left) / 4096.0, 0.5, 0.05);
}

}  // namespace
}  // namespace frameless
