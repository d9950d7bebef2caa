#include "cmd/scene_argument.h"

#include <thread>

#include "scene/scene_file.h"
#include "util/json_reader.h"

namespace frameless::cmd {

Scene load_scene_argument(const std::string& path, const SceneOverrides& overrides) {
  if (overrides.shadows.empty() && overrides.shadow_rays == 0)
    return path.empty() ? load_builtin_scene() : load_scene_file(path);
  const std::string name = path.empty() ? "<built-in scene>" : path;
  nlohmann::json document = path.empty() ? parse_json_text(kBuiltinSceneJson, name) : parse_json_file(path);
  // Applied to the document, so the loader checks the result as it checks any scene.
  nlohmann::json& shadows = document["shadows"];
  if (!shadows.is_object()) shadows = nlohmann::json::object();
  if (!overrides.shadows.empty()) shadows["method"] = overrides.shadows;
  if (!shadows.contains("method")) shadows["method"] = "hard";
  if (overrides.shadow_rays) shadows["rays"] = overrides.shadow_rays;
  else if (shadows["method"] != "beam") shadows.erase("rays");
  std::filesystem::path base = path.empty() ? std::filesystem::current_path() : std::filesystem::path(path).parent_path();
  return load_scene_json(document, name, base);
}

void add_shadow_options(CLI::App* command, SceneOverrides& overrides) {
  command->add_option("--shadows", overrides.shadows, "Shadow method for spherical lights (default: the scene's)")
      ->check(CLI::IsMember({"hard", "beam", "approximate", "stochastic"}));
  command->add_option("--shadow-rays", overrides.shadow_rays, "Rays per light of the beam method (default: the scene's)")
      ->check(CLI::Range(1, 1024));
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
