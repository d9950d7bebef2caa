#pragma once
// Scenes and comparisons the engine's tests share.

#include <cstdint>
#include <memory>
#include <vector>

#include <nlohmann/json.hpp>

#include "render/still.h"
#include "formats/scene_file.h"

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

// The still renderer's picture of `camera` (one sample a pixel), as RGBA8 words: what a View's
// pixels converge to.
inline std::vector<uint32_t> still_rgba(const Scene& scene, const CameraSpec& camera, int w, int h) {
  Image image = render_still(scene, camera, {.width = w, .height = h, .threads = 1}).image;
  std::vector<uint32_t> rgba(image.pixels.size());
  for (size_t i = 0; i < rgba.size(); ++i) rgba[i] = pack_rgba8(image.pixels[i]);
  return rgba;
}

inline size_t count_differences(const std::vector<uint32_t>& a, const std::vector<uint32_t>& b) {
  size_t n = 0;
  for (size_t i = 0; i < a.size(); ++i) n += a[i] != b[i];
  return n;
}

}  // namespace frameless::engine
