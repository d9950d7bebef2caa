#include "scene/camera.h"

#include <fmt/format.h>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>

#include <cmath>

#include "util/check.h"

namespace frameless {
namespace {
bool finite(glm::vec3 v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
}  // namespace

std::string CameraSpec::to_string() const {
  return fmt::format("camera{{eye=[{}, {}, {}], look_at=[{}, {}, {}], up=[{}, {}, {}], fov={}}}", eye.x, eye.y,
                     eye.z, look_at.x, look_at.y, look_at.z, up.x, up.y, up.z, fov_degrees);
}

std::optional<CameraProblem> find_camera_problem(const CameraSpec& spec) {
  if (!finite(spec.eye)) return CameraProblem{"eye", "must be finite"};
  if (!finite(spec.look_at)) return CameraProblem{"look_at", "must be finite"};
  if (!finite(spec.up)) return CameraProblem{"up", "must be finite"};
  if (!std::isfinite(spec.fov_degrees) || !(spec.fov_degrees > 0.0f) || !(spec.fov_degrees < 180.0f))
    return CameraProblem{"fov", fmt::format("{} is out of range: must be in (0, 180)", spec.fov_degrees)};
  glm::vec3 view = spec.look_at - spec.eye;
  float view_length = glm::length(view);
  if (!(view_length > 1e-6f * (1.0f + glm::length(spec.eye))))
    return CameraProblem{"look_at", "must differ from eye"};
  float up_length = glm::length(spec.up);
  if (!(up_length > 1e-12f)) return CameraProblem{"up", "must not be the zero vector"};
  float sine = glm::length(glm::cross(view / view_length, spec.up / up_length));
  if (!(sine > 1e-4f)) return CameraProblem{"up", "must not be parallel to the view direction"};
  return std::nullopt;
}

Camera::Camera(const CameraSpec& spec, int width, int height) : spec_(spec), width_(width), height_(height) {
  FRAMELESS_CHECK(!find_camera_problem(spec));
  FRAMELESS_CHECK(width > 0 && height > 0);
  forward_ = glm::normalize(spec.look_at - spec.eye);
  glm::vec3 right = glm::normalize(glm::cross(forward_, spec.up));
  glm::vec3 up = glm::cross(right, forward_);
  float half_height = std::tan(glm::radians(spec.fov_degrees) * 0.5f);
  float pixel = 2.0f * half_height / float(height);
  right_ = right * pixel;
  down_ = -up * pixel;
  top_left_ = forward_ - right_ * (0.5f * float(width)) - down_ * (0.5f * float(height));
}

bool Camera::project(glm::vec3 p, float& x, float& y, float& forward_distance) const {
  const glm::vec3 d = p - spec_.eye;
  forward_distance = glm::dot(d, forward_);
  if (!(forward_distance > 1e-6f)) return false;
  // d / forward_distance = forward_ + (x - w/2) right_ + (y - h/2) down_, with right_ and down_
  // orthogonal to forward_ and to each other.
  const glm::vec3 q = d / forward_distance;
  x = 0.5f * float(width_) + glm::dot(q, right_) / glm::dot(right_, right_);
  y = 0.5f * float(height_) + glm::dot(q, down_) / glm::dot(down_, down_);
  return true;
}

}  // namespace frameless
