#include "scene/camera_path.h"

#include <fmt/format.h>

#include "util/json_reader.h"

namespace frameless {

namespace {

// The members a camera message and a camera path share; `time` where `with_time`.
CameraPathFrame read_frame(const JsonReader& r, bool with_time) {
  if (with_time) {
    r.expect_keys({"eye", "look_at", "up", "fov", "time"});
  } else {
    r.expect_keys({"eye", "look_at", "up", "fov"});
  }
  CameraPathFrame f;
  f.camera.eye = r.at("eye").vec3();
  f.camera.look_at = r.at("look_at").vec3();
  if (auto up = r.find("up")) f.camera.up = up->vec3();
  f.camera.fov_degrees = float(r.at("fov").number_in(0, 180, true, true));
  if (with_time)
    if (auto t = r.find("time")) f.time = float(t->number_in(0, 1e6, false, false));
  if (auto problem = find_camera_problem(f.camera)) {
    if (r.has(problem->field)) r.at(problem->field).fail(problem->problem);
    r.fail(problem->field + " " + problem->problem);
  }
  return f;
}

}  // namespace

CameraSpec read_camera_json(const std::string& text_or_path) {
  const bool text = !text_or_path.empty() && text_or_path.front() == '{';
  const std::string name = text ? "--camera" : text_or_path;
  const nlohmann::json document = text ? parse_json_text(text_or_path, name) : parse_json_file(text_or_path);
  return read_frame(JsonReader(document, name), false).camera;
}

std::vector<CameraPathFrame> read_camera_path(const std::string& path) {
  const nlohmann::json document = parse_json_file(path);
  const JsonReader root(document, path);
  root.expect_keys({"cameras"});
  const JsonReader cameras = root.at("cameras");
  cameras.expect_array();
  if (cameras.size() == 0) cameras.fail("the path has no cameras");
  if (cameras.size() > kMaxCameraPathFrames)
    cameras.fail(fmt::format("{} cameras: at most {}", cameras.size(), kMaxCameraPathFrames));
  std::vector<CameraPathFrame> frames;
  frames.reserve(cameras.size());
  for (size_t i = 0; i < cameras.size(); ++i) {
    frames.push_back(read_frame(cameras[i], true));
  }
  return frames;
}

}  // namespace frameless
