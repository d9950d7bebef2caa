#pragma once
// The optional SCENE argument every subcommand takes: a scene file, or the built-in scene.

#include <CLI/CLI.hpp>
#include <string>

#include "scene/scene.h"
#include "scene/scene_catalog.h"

namespace frameless::cmd {

// What the command line may change in the scene before it is built.
struct SceneOverrides {
  std::string shadows;  // a shadow method; empty: the scene's
  int shadow_rays = 0;  // the beam method's rays; 0: the scene's
  uint64_t sphere_count = 0;  // every generated sphere set's count; 0: the scene's
  bool any() const { return !shadows.empty() || shadow_rays || sphere_count; }
};

// An empty path means the built-in default scene.
Scene load_scene_argument(const std::string& path, const SceneOverrides& overrides = {});

// What `serve` serves: each argument a scene file or a folder of them (its *.json files in name
// order, default.json first),
// each scene named by its file's name less .json; the built-in scene as "default" when none.
// Throws UserError for a scene file that does not load, a folder without scenes (a folder's scene
// that does not load is left out with a warning), or a repeated name.
SceneCatalog load_scene_catalog(const std::vector<std::string>& paths, const SceneOverrides& overrides = {});

// The options every subcommand shares: the optional SCENE and --threads (0: one per core).
void add_scene_argument(CLI::App* command, std::string& scene);
// --shadows METHOD and --shadow-rays N.
// --shadows, --shadow-rays and --sphere-count.
void add_shadow_options(CLI::App* command, SceneOverrides& overrides);
void add_threads_option(CLI::App* command, int& threads);
int resolve_threads(int threads);

}  // namespace frameless::cmd
