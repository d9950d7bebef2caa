#pragma once
// Loading scenes from the JSON scene format (scenes/README.md). Every problem in the input is a
// UserError naming the file, the JSON pointer and what is wrong.

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "scene/scene.h"

namespace frameless {

// A scene file (JSON) or a model file.
Scene load_scene_file(const std::string& path);

// `name` is what errors call the document; relative file paths resolve against base_dir.
// model_file: the document is model_scene_document's, for the model file `name` (its problems
// are then the file's, without a JSON path).
Scene load_scene_json(const nlohmann::json& document, const std::string& name,
                      const std::filesystem::path& base_dir, bool model_file = false);

// The scene a model file (formats/model_file.h: .gltf, .glb, .obj, ...) is on its own: the model,
// its cameras and lights, soft shadows sampled on its emitters. load_scene_file takes a model
// file through it.
nlohmann::json model_scene_document(const std::string& path);

// The built-in default scene (scenes/default.json, compiled into the binary).
Scene load_builtin_scene();
// The built-in scene loaded once for the whole process and shared (it is immutable): for the
// many tests that render it.
std::shared_ptr<const Scene> shared_builtin_scene();
extern const char* const kBuiltinSceneJson;

}  // namespace frameless
