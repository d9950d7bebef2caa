#include "cmd/scene_argument.h"

#include "scene/scene_file.h"

namespace frameless::cmd {

Scene load_scene_argument(const std::string& path) {
  return path.empty() ? load_builtin_scene() : load_scene_file(path);
}

}  // namespace frameless::cmd
