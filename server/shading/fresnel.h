#pragma once
// Reflection and refraction at a smooth interface: Schlick's approximation to the Fresnel
// equations (PAPER-NOTES.md, "dielectric"), Snell refraction and the mirror direction.

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <optional>

namespace frameless::shading {

// R0 = ((eta - 1) / (eta + 1))^2: the reflectance at normal incidence for a relative index eta.
inline float schlick_r0(float eta) {
  float r = (eta - 1.0f) / (eta + 1.0f);
  return r * r;
}

// ks(cos) = R0 + (1 - R0)(1 - cos)^5, cos the cosine between the (outside) direction and the
// normal. kt = 1 - ks by conservation of energy.
inline float schlick(float cosine, float r0) {
  float m = 1.0f - glm::clamp(cosine, 0.0f, 1.0f);
  float m2 = m * m;
  return r0 + (1.0f - r0) * m2 * m2 * m;
}

inline glm::vec3 reflect(glm::vec3 d, glm::vec3 n) { return d - 2.0f * glm::dot(d, n) * n; }

// Refraction of unit direction d through a surface with unit normal n facing against d
// (dot(d, n) <= 0); eta = n_from / n_to. Empty on total internal reflection.
struct Refraction {
  glm::vec3 direction;
  float cos_transmitted;
};
inline std::optional<Refraction> refract(glm::vec3 d, glm::vec3 n, float eta) {
  float cos_i = -glm::dot(d, n);
  float sin2_t = eta * eta * (1.0f - cos_i * cos_i);
  if (sin2_t >= 1.0f) return std::nullopt;
  float cos_t = std::sqrt(1.0f - sin2_t);
  return Refraction{glm::normalize(eta * d + (eta * cos_i - cos_t) * n), cos_t};
}

// The split of a dielectric interface into reflected and transmitted parts (ks + kt = 1).
// When the ray leaves the dense medium (eta > 1) Schlick takes the cosine of the transmitted
// angle, which keeps the approximation symmetric; total internal reflection gives ks = 1.
struct DielectricSplit {
  float ks = 1.0f;
  float kt = 0.0f;
  std::optional<Refraction> refraction;
};
inline DielectricSplit dielectric_split(glm::vec3 d, glm::vec3 n, float eta, float r0) {
  DielectricSplit split;
  split.refraction = refract(d, n, eta);
  if (!split.refraction) return split;
  float cosine = eta > 1.0f ? split.refraction->cos_transmitted : -glm::dot(d, n);
  split.ks = schlick(cosine, r0);
  split.kt = 1.0f - split.ks;
  return split;
}

}  // namespace frameless::shading
