#pragma once
// Objects that move while the picture renders (section 4 of the paper): kept outside the static
// BVH, so moving them never rebuilds it. Their motion is a closed-form function of scene time,
// so any thread can place them at the time of its own sample without shared mutable state: a
// frameless pixel sees the balls where they are when it is traced, a synchronous frame sees them
// at the frame's time.

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

namespace frameless {

// A ball bouncing under gravity on a horizontal plane without losing energy: its lowest point
// touches height `floor` (along `up`) once per period and it rises to `peak` above it.
struct BouncingSphere {
  glm::vec3 rest{0.0f};  // the centre at contact, projected onto the floor plus the radius
  float radius = 1.0f;
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  float gravity = 9.81f;  // > 0
  float peak = 1.0f;      // highest gap between the ball's bottom and the floor
  float phase = 0.0f;     // seconds since the last contact at time 0
  uint32_t material = 0;
  uint32_t object = 0;

  // Built from where the ball is at time 0: centre, radius, the floor's height and the upward
  // speed it has then (negative: falling).
  static BouncingSphere starting_at(glm::vec3 center, float radius, glm::vec3 up, float floor, float gravity,
                                    float upward_speed);

  float period() const;
  glm::vec3 center_at(float time) const;
};

struct DynamicHit {
  float t = 0.0f;
  glm::vec3 normal{0.0f};  // outward, unit
  uint32_t material = 0;
  uint32_t object = 0;
};

class DynamicObjects {
 public:
  void add(const BouncingSphere& sphere) { spheres_.push_back(sphere); }
  bool empty() const { return spheres_.empty(); }
  const std::vector<BouncingSphere>& spheres() const { return spheres_; }

  // The nearest hit with t in (t_min, t_max) at the given time; t_max shrinks to it.
  bool intersect(glm::vec3 origin, glm::vec3 direction, float t_min, float& t_max, float time, DynamicHit& hit) const;
  bool occluded(glm::vec3 origin, glm::vec3 direction, float t_min, float t_max, float time) const;

 private:
  // A few dozen balls: a linear scan is cheaper than keeping any structure up to date.
  std::vector<BouncingSphere> spheres_;
};

// Nearest root of |o + t d - c| = r with t in (t_min, t_max); d unit. Shared with the tests.
bool intersect_sphere(glm::vec3 o, glm::vec3 d, glm::vec3 c, float r, float t_min, float t_max, float& t);

}  // namespace frameless
