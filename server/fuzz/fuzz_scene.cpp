// libFuzzer target: the scene loader and every file it reads, and the camera paths of
// `render --camera-path`. The first byte picks what the rest is: a scene document itself, one
// of the files a fixed scene names (PLY, OBJ, sphere set, Bezier patches, a NURBS surface file,
// a PNG texture, a NRRD volume, raw volume samples, a glTF or GLB model, the MTL of an OBJ
// model), written to a private folder, or a camera path file. A load either succeeds or
// throws a UserError; anything else (a crash, a hang, an allocation past the lowered scene
// budget) is a bug.
#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "scene/camera_path.h"
#include "scene/scene_budget.h"
#include "formats/scene_file.h"
#include "util/json_reader.h"
#include "util/user_error.h"

using namespace frameless;

namespace {

struct Kind {
  const char* file;    // the name the input is written to ("" for the scene itself)
  const char* object;  // the object of the fixed scene that reads it
};

const Kind kKinds[] = {
    {"", ""},
    {"in.ply", R"({"type": "mesh", "file": "in.ply", "material": "m"})"},
    {"in.obj", R"({"type": "mesh", "file": "in.obj", "material": "m"})"},
    {"in.bin", R"({"type": "sphere_set", "file": "in.bin", "material": "m"})"},
    {"in.bpt", R"({"type": "bezier_patches", "file": "in.bpt", "subdivision_depth": 2, "material": "m"})"},
    {"in.json", R"({"type": "nurbs_set", "file": "in.json", "subdivision_depth": 1, "material": "m"})"},
    {"in.png", R"({"type": "sphere", "center": [0, 0, 0], "radius": 1, "material": "t"})"},
    {"cameras.json", ""},  // a camera path, read by itself
    {"in.nrrd", R"({"type": "volume", "file": "in.nrrd", "material": "m"})"},
    {"in.raw", R"({"type": "volume", "file": "in.raw", "raw": {"size": [4, 4, 4], "type": "uint16"}, "material": "m"})"},
    // Models as authored (formats/model_file): a glTF, a GLB, and the MTL of a fixed OBJ.
    {"in.gltf", R"({"type": "model", "file": "in.gltf"})"},
    {"in.glb", R"({"type": "model", "file": "in.glb"})"},
    {"in.mtl", R"({"type": "model", "file": "with_mtl.obj"})"},
};

// The OBJ the MTL input is read through: a textured, two-material quad.
constexpr const char* kObjWithMtl =
    "mtllib in.mtl\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
    "usemtl a\nf 1/1 2/2 3/3\nusemtl b\nf 1/1 3/3 4/4\n";

// The fuzzer's files, in a folder of its own removed when it exits.
struct FuzzFolder {
  std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("frameless-fuzz-scene-" + std::to_string(::getpid()));
  FuzzFolder() { std::filesystem::create_directories(path); }
  ~FuzzFolder() {
    std::error_code ignored;
    std::filesystem::remove_all(path, ignored);
  }
};

const std::filesystem::path& folder() {
  static const FuzzFolder f;
  static const bool obj_written = [] { return bool(std::ofstream(f.path / "with_mtl.obj") << kObjWithMtl); }();
  (void)obj_written;
  return f.path;
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  SceneBudget::set_default_limit(size_t(256) << 20);  // within libFuzzer's 2 GB RSS limit
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size == 0) return 0;
  const Kind& kind = kKinds[data[0] % std::size(kKinds)];
  std::string rest(reinterpret_cast<const char*>(data) + 1, size - 1);
  try {
    nlohmann::json doc;
    if (!*kind.object && *kind.file) {
      std::ofstream(folder() / kind.file, std::ios::binary | std::ios::trunc) << rest;
      (void)read_camera_path((folder() / kind.file).string());
      return 0;
    }
    if (!*kind.file) {
      doc = parse_json_text(rest, "fuzz.json");
    } else {
      std::ofstream(folder() / kind.file, std::ios::binary | std::ios::trunc) << rest;
      doc = nlohmann::json::parse(R"({"camera": {"eye": [0, 0, 5], "look_at": [0, 0, 0]},
        "materials": {"m": {"type": "diffuse"}}, "lights": [{"type": "point", "position": [2, 3, 4]}]})");
      doc["objects"].push_back(nlohmann::json::parse(kind.object));
      if (std::string_view(kind.file) == "in.png") {
        doc["textures"]["image"] = {{"type", "image"}, {"file", "in.png"}};
        doc["materials"]["t"] = {{"type", "diffuse"}, {"texture", "image"}};
      }
    }
    Scene scene = load_scene_json(doc, "fuzz.json", folder());
  } catch (const UserError&) {
    // the expected refusal
  }
  return 0;
}
