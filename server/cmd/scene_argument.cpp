#include "cmd/scene_argument.h"

#include <thread>

#include "scene/scene_file.h"

namespace frameless::cmd {

Scene load_scene_argument(const std::string& path) {
  return path.empty() ? load_builtin_scene() : load_scene_file(path);
}

void add_scene_argument(CLI::App* command, std::string& scene) {
  command->add_option("scene", scene, "Scene file (JSON); the built-in default scene when omitted");
}

void add_threads_option(CLI::App* command, int& threads) {
  command->add_option("--threads", threads, "Render threads (default: one per core)")->check(CLI::Range(1, 1024));
}

int resolve_threads(int threads) { return threads ? threads : int(std::max(1u, std::thread::hardware_concurrency())); }

}  // namespace frameless::cmd
