#include "cmd/scene_argument.h"

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fmt/format.h>
#include <thread>

#include "formats/model_file.h"
#include "formats/scene_file.h"
#include "util/json_reader.h"
#include "util/log.h"
#include "util/user_error.h"

namespace frameless::cmd {

namespace {

Scene load_with_overrides(const std::string& path, const SceneOverrides& overrides) {
  if (!overrides.any()) return path.empty() ? load_builtin_scene() : load_scene_file(path);
  const std::string name = path.empty() ? "<built-in scene>" : path;
  const bool model = !path.empty() && is_model_file(path);
  nlohmann::json document = path.empty() ? parse_json_text(kBuiltinSceneJson, name)
                            : model       ? model_scene_document(path)
                                          : parse_json_file(path);
  // Applied to the document, so the loader checks the result as it checks any scene.
  if (!overrides.shadows.empty() || overrides.shadow_rays) {
    nlohmann::json& shadows = document["shadows"];
    if (!shadows.is_object()) shadows = nlohmann::json::object();
    if (!overrides.shadows.empty()) shadows["method"] = overrides.shadows;
    if (!shadows.contains("method")) shadows["method"] = "hard";
    if (overrides.shadow_rays) shadows["rays"] = overrides.shadow_rays;
    else if (shadows["method"] != "beam") shadows.erase("rays");
  }
  if (overrides.sphere_count && document.contains("objects") && document["objects"].is_array())
    for (nlohmann::json& object : document["objects"])
      if (object.is_object() && object.value("type", "") == "sphere_set" && object.contains("generate") &&
          object["generate"].is_object())
        object["generate"]["count"] = overrides.sphere_count;
  std::filesystem::path base = path.empty() ? std::filesystem::current_path() : std::filesystem::path(path).parent_path();
  return load_scene_json(document, name, base, model);
}

}  // namespace

Scene load_scene_argument(const std::string& path, const SceneOverrides& overrides) {
  Scene scene = load_with_overrides(path, overrides);
  // What was not taken as authored (a model's default light, an unreadable texture): said once.
  for (const std::string& note : scene.notes) log::warning("{}: {}", path.empty() ? "<built-in scene>" : path, note);
  return scene;
}

SceneCatalog load_scene_catalog(const std::vector<std::string>& paths, const SceneOverrides& overrides) {
  SceneCatalog catalog;
  auto add = [&](const std::string& file) {
    auto start = std::chrono::steady_clock::now();
    auto scene = std::make_shared<const Scene>(load_scene_argument(file, overrides));
    std::string name = file.empty() ? "default" : std::filesystem::path(file).stem().string();
    catalog.add(name, file.empty() ? "<built-in scene>" : file, scene);
    if (paths.size() != 1 || std::filesystem::is_directory(paths[0]))
      log::info("scene \"{}\" from {} loaded in {:.2f} s", name, file.empty() ? "the built-in scene" : file,
                std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  };
  if (paths.empty()) add("");
  for (const std::string& path : paths) {
    std::error_code ec;
    if (!std::filesystem::is_directory(path, ec)) {
      add(path);
      continue;
    }
    std::vector<std::string> files;
    for (const auto& entry : std::filesystem::directory_iterator(path, ec))
      if ((entry.path().extension() == ".json" || is_model_file(entry.path().string())) && entry.is_regular_file(ec))
        files.push_back(entry.path().string());
    if (ec) throw UserError({path, ""}, fmt::format("cannot list the folder: {}", ec.message()));
    if (files.empty())
      throw UserError({path, ""},
                      "the folder has no scene files (*.json) or model files (.gltf, .glb, .obj, .ply, .stl, .off)");
    // In name order, but the folder's default.json first: the scene a new session starts with.
    std::sort(files.begin(), files.end(), [](const std::string& a, const std::string& b) {
      auto is_default = [](const std::string& f) { return std::filesystem::path(f).stem() == "default"; };
      return is_default(a) != is_default(b) ? is_default(a) : a < b;
    });
    // A folder's scene that does not load (its data absent here, say) is left out with its one
    // line; the folder serves the others. A scene named on its own must load.
    size_t loaded = 0;
    for (const std::string& f : files) {
      try {
        add(f);
        ++loaded;
      } catch (const UserError& e) {
        log::warning("not serving {}", e.what());
      }
    }
    if (!loaded) throw UserError({path, ""}, "none of the folder's scenes loads (the lines above say why)");
  }
  return catalog;
}

void add_shadow_options(CLI::App* command, SceneOverrides& overrides) {
  command->add_option("--shadows", overrides.shadows, "Shadow method for spherical lights (default: the scene's)")
      ->check(CLI::IsMember({"hard", "beam", "approximate", "stochastic"}));
  command->add_option("--shadow-rays", overrides.shadow_rays, "Rays per light of the beam method (default: the scene's)")
      ->check(CLI::Range(1, 1024));
  command->add_option("--sphere-count", overrides.sphere_count,
                      "Spheres in each generated sphere set, the crack's included (default: the scene's)")
      ->check(CLI::Range(uint64_t(1), uint64_t(100'000'000)));
}

void add_scene_argument(CLI::App* command, std::string& scene) {
  command->add_option("scene", scene, "Scene file (JSON); the built-in default scene when omitted");
}

void add_threads_option(CLI::App* command, int& threads) {
  command->add_option("--threads", threads, "Render threads (default: one per core)")
      ->check(CLI::Range(1, 1024))
      ->default_str("");
}

int resolve_threads(int threads) { return threads ? threads : int(std::max(1u, std::thread::hardware_concurrency())); }

}  // namespace frameless::cmd
