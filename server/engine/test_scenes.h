#pragma once
// Scenes the engine's tests share.

#include <memory>

#include <nlohmann/json.hpp>

#include "scene/scene_file.h"

namespace frameless::engine {

// A red ball bouncing on a floor under a point light, seen from the front by a still camera.
inline std::shared_ptr<const Scene> bouncing_ball_scene() {
  static std::shared_ptr<const Scene> scene = std::make_shared<Scene>(load_scene_json(nlohmann::json::parse(R"({
    "camera": {"eye": [0, 1.5, 6], "look_at": [0, 1.5, 0], "fov": 45},
    "lights": [{"type": "point", "position": [3, 8, 4]}],
    "materials": {"floor": {"type": "diffuse"}, "ball": {"type": "diffuse", "color": [0.9, 0.2, 0.1]}},
    "objects": [
      {"type": "plane", "point": [0, 0, 0], "normal": [0, 1, 0], "size": 20, "material": "floor"},
      {"type": "sphere", "center": [0, 2.5, 0], "radius": 0.5, "material": "ball",
       "motion": {"type": "bounce", "floor": 0}}]})"), "bouncing", "."));
  return scene;
}

}  // namespace frameless::engine
