#pragma once
// A camera path: the cameras (and scene times) of a sequence of frames, read from a JSON file
//   {"cameras": [{"eye": [x,y,z], "look_at": [x,y,z], "up": [x,y,z], "fov": 40, "time": 0.0}, ...]}
// `frameless render --camera-path` renders every one in one process: the motion benchmark's
// "gold" frames (the ideal image of each display instant) come from it.

#include <string>
#include <vector>

#include "scene/camera.h"

namespace frameless {

struct CameraPathFrame {
  CameraSpec camera;
  float time = 0.0f;  // scene seconds: where moving objects are
};

inline constexpr size_t kMaxCameraPathFrames = 100000;

// Throws UserError naming the file, the JSON path and the problem.
std::vector<CameraPathFrame> read_camera_path(const std::string& path);

// One camera, {"eye", "look_at", "up", "fov"} (what the page copies), from a JSON text when
// `text_or_path` starts with "{", else from that file. Throws UserError as above.
CameraSpec read_camera_json(const std::string& text_or_path);

}  // namespace frameless
