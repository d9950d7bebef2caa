#pragma once
// A pinhole camera: eye, look_at, up and a vertical field of view; the aspect ratio follows the
// image. CameraSpec is what users and clients send; Camera turns pixel positions into rays.

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <string>

namespace frameless {

struct Ray {
  glm::vec3 origin;
  glm::vec3 direction;  // unit
};

struct CameraSpec {
  glm::vec3 eye{0.0f, 0.0f, 5.0f};
  glm::vec3 look_at{0.0f};
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float fov_degrees = 45.0f;  // vertical, in (0, 180)

  std::string to_string() const;
};

// What is wrong with a camera, naming the field, or nothing: non-finite values, eye == look_at,
// a zero up vector or one parallel to the view, fov outside (0, 180).
struct CameraProblem {
  std::string field;
  std::string problem;
};
std::optional<CameraProblem> find_camera_problem(const CameraSpec& spec);

class Camera {
 public:
  // spec must be valid (find_camera_problem returns nothing).
  Camera(const CameraSpec& spec, int width, int height);

  // The ray through image position (x, y) in pixels: (0, 0) is the top-left corner of the
  // image, (width, height) the bottom-right one; pixel (i, j) has its centre at (i+.5, j+.5).
  // Inline: render threads make one per traced pixel.
  Ray ray(float x, float y) const { return {spec_.eye, glm::normalize(top_left_ + x * right_ + y * down_)}; }
  // ray() at n <= 16 positions, the same bits, computed across the rays so that the arithmetic
  // vectorises: a packet's square roots and divisions overlap instead of waiting on each other.
  void rays(const float* x, const float* y, int n, Ray* out) const {
    float dx[16], dy[16], dz[16], scale[16];
    for (int i = 0; i < n; ++i) {
      dx[i] = top_left_.x + x[i] * right_.x + y[i] * down_.x;
      dy[i] = top_left_.y + x[i] * right_.y + y[i] * down_.y;
      dz[i] = top_left_.z + x[i] * right_.z + y[i] * down_.z;
    }
    for (int i = 0; i < n; ++i) scale[i] = 1.0f / std::sqrt(dx[i] * dx[i] + dy[i] * dy[i] + dz[i] * dz[i]);
    for (int i = 0; i < n; ++i) out[i] = {spec_.eye, glm::vec3(dx[i] * scale[i], dy[i] * scale[i], dz[i] * scale[i])};
  }
  // Where world point p appears: its image position (x, y) and its distance along the view
  // direction, or false when it is not in front of the eye. The inverse of ray().
  bool project(glm::vec3 p, float& x, float& y, float& forward_distance) const;
  const glm::vec3& forward() const { return forward_; }
  // The ray directions before normalizing: top_left() + x right() + y down() at image
  // position (x, y); right() and down() span one pixel each, and every such direction's
  // component along forward() is 1, so a point's forward distance is its ray parameter.
  const glm::vec3& top_left() const { return top_left_; }
  const glm::vec3& right() const { return right_; }
  const glm::vec3& down() const { return down_; }

  const CameraSpec& spec() const { return spec_; }
  int width() const { return width_; }
  int height() const { return height_; }

 private:
  CameraSpec spec_;
  int width_;
  int height_;
  glm::vec3 forward_, right_, down_;  // right_ and down_ span one pixel each
  glm::vec3 top_left_;                 // direction through image position (0, 0)
};

}  // namespace frameless
