#pragma once
// The optional SCENE argument every subcommand takes: a scene file, or the built-in scene.

#include <string>

#include "scene/scene.h"

namespace frameless::cmd {

// An empty path means the built-in default scene.
Scene load_scene_argument(const std::string& path);

}  // namespace frameless::cmd
