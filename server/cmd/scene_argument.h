#pragma once
// The optional SCENE argument every subcommand takes: a scene file, or the built-in scene.

#include <CLI/CLI.hpp>
#include <string>

#include "scene/scene.h"

namespace frameless::cmd {

// An empty path means the built-in default scene.
Scene load_scene_argument(const std::string& path);

// The options every subcommand shares: the optional SCENE and --threads (0: one per core).
void add_scene_argument(CLI::App* command, std::string& scene);
void add_threads_option(CLI::App* command, int& threads);
int resolve_threads(int threads);

}  // namespace frameless::cmd
