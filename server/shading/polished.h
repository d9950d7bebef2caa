#pragma once
// The angle-dependent diffuse weight of the coupled (polished) model, in the clamped-RGB form
// of PAPER-NOTES.md: kd le max(0, n.l) is multiplied by
// (28/23)(1 - R0)[1 - (1 - n.l/2)^5][1 - (1 - n.e/2)^5].

#include <algorithm>

namespace frameless::shading {

inline float coupled_diffuse_weight(float n_dot_l, float n_dot_e, float r0) {
  auto fade = [](float c) {
    float m = 1.0f - 0.5f * std::clamp(c, 0.0f, 1.0f);
    float m2 = m * m;
    return 1.0f - m2 * m2 * m;
  };
  return (28.0f / 23.0f) * (1.0f - r0) * fade(n_dot_l) * fade(n_dot_e);
}

}  // namespace frameless::shading
