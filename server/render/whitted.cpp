#include "render/whitted.h"

#include <glm/common.hpp>
#include <glm/exponential.hpp>
#include <glm/geometric.hpp>
#include <variant>

#include "shading/fresnel.h"
#include "shading/polished.h"
#include "util/check.h"

namespace frameless {
namespace {

// Contributions below this fraction of the pixel cannot change an 8-bit value: skip the ray.
constexpr float kNegligibleWeight = 1.0f / 512.0f;

float phong(glm::vec3 n, glm::vec3 l, glm::vec3 e, float exponent) {
  glm::vec3 h = glm::normalize(l + e);
  return std::pow(glm::max(0.0f, glm::dot(h, n)), exponent);
}

}  // namespace

glm::vec3 WhittedTracer::material_color(int texture, glm::vec3 color, const SurfaceHit& hit) const {
  return texture < 0 ? color : shading::texture_color(scene_.textures[size_t(texture)], hit.point, hit.uv);
}

PrimarySample WhittedTracer::trace_primary(const Ray& ray, SampleContext& context) const {
  ++context.counts.primary;
  SurfaceHit hit;
  if (!scene_.intersect(ray, 0.0f, HUGE_VALF, hit, context.state)) return background_sample(ray);
  return hit_sample(ray, hit, shade_primary_hit(ray, hit, context));
}

glm::vec3 WhittedTracer::shade_primary_hit(const Ray& ray, const SurfaceHit& hit, SampleContext& context,
                                           const LightVisibility* known) const {
  return shade(ray, hit, 0, 1.0f, context, known);
}

namespace {

// Whether shade() asks for the lights' shadow terms at a hit with this material: all but the
// inside of a dielectric (light there arrives only through its surface) and an emitter.
bool shades_with_lights(const shading::Material& material, bool front) {
  if (std::holds_alternative<shading::Emissive>(material)) return false;
  return front || !std::holds_alternative<shading::Dielectric>(material);
}

}  // namespace

bool WhittedTracer::primary_visibility(const Ray* rays, const SurfaceHit* hits, const bool* active, int count,
                                       LightVisibility (*known)[kPacketLights], SampleContext& context) const {
  const size_t lights = scene_.lights.size();
  if (lights > kPacketLights) return false;
  for (size_t l = 0; l < lights; ++l)
    if (!shadows_.hard_rays_only(l)) return false;
  FRAMELESS_CHECK(count <= 16);
  glm::vec3 points[16], normals[16];
  bool needed[16];
  for (int i = 0; i < count; ++i) {
    needed[i] = false;
    if (!active[i]) continue;
    // As shade() finds them: the geometric normal facing the ray.
    const bool front = glm::dot(rays[i].direction, hits[i].geometric_normal) < 0.0f;
    needed[i] = shades_with_lights(scene_.materials[hits[i].material], front);
    points[i] = hits[i].point;
    normals[i] = front ? hits[i].geometric_normal : -hits[i].geometric_normal;
  }
  float s[16];
  glm::vec3 to_light[16];
  for (size_t l = 0; l < lights; ++l) {
    shadows_.hard_visibility(points, normals, needed, count, l, s, to_light, context);
    for (int i = 0; i < count; ++i)
      if (needed[i]) known[i][l] = {s[i], to_light[i]};
  }
  return true;
}



glm::vec3 WhittedTracer::trace(const Ray& ray, int depth, float weight, SampleContext& context) const {
  ++context.counts.secondary;
  SurfaceHit hit;
  if (!scene_.intersect(ray, 0.0f, HUGE_VALF, hit, context.state)) return scene_.background_radiance(ray.direction);
  return shade(ray, hit, depth, weight, context);
}

glm::vec3 WhittedTracer::shade(const Ray& ray, const SurfaceHit& hit, int depth, float weight,
                               SampleContext& context, const LightVisibility* known) const {
  const bool front = glm::dot(ray.direction, hit.geometric_normal) < 0.0f;
  const glm::vec3 n = front ? hit.shading_normal : -hit.shading_normal;  // facing the viewer
  const glm::vec3 ng = front ? hit.geometric_normal : -hit.geometric_normal;
  const glm::vec3 e = -ray.direction;
  const glm::vec3 p = hit.point;
  const float eps = scene_.ray_epsilon();
  const bool deeper = depth < scene_.settings.max_depth;

  auto reflected = [&](float k) -> glm::vec3 {
    if (!deeper || weight * k < kNegligibleWeight) return glm::vec3(0.0f);
    return trace({p + ng * eps, shading::reflect(ray.direction, n)}, depth + 1, weight * k, context);
  };

  // The sum over lights of s (Equation 1) times a material's term for the light's direction.
  auto lit_by = [&](auto term) -> glm::vec3 {
    glm::vec3 L(0.0f);
    for (size_t i = 0; i < scene_.lights.size(); ++i) {
      glm::vec3 l;
      float s = known ? known[i].s : shadows_.visibility(p, ng, i, l, context);
      if (known) l = known[i].to_light;
      if (s > 0.0f) L += s * term(scene_.lights[i], l);
    }
    return L;
  };

  struct Shade {
    const WhittedTracer& self;
    const SurfaceHit& hit;
    const Ray& ray;
    bool front;
    glm::vec3 n, ng, e, p;
    float eps;
    bool deeper;
    int depth;
    float weight;
    SampleContext& context;
    decltype(reflected)& reflect_along;
    decltype(lit_by)& over_lights;

    glm::vec3 operator()(const shading::Diffuse& m) const {
      const glm::vec3 kd = self.material_color(m.texture, m.color, hit);
      return kd * self.scene_.ambient.at(n) + over_lights([&](const Light& light, glm::vec3 l) {
               return kd * light.color * glm::max(0.0f, glm::dot(n, l));
             });
    }

    glm::vec3 operator()(const shading::Metal& m) const {
      const glm::vec3 color = self.material_color(m.texture, m.color, hit);
      glm::vec3 L = over_lights([&](const Light& light, glm::vec3 l) {
        return color * light.color * phong(n, l, e, m.phong_exponent);
      });
      float k = glm::max(color.x, glm::max(color.y, color.z));
      return L + color * reflect_along(k);
    }

    glm::vec3 operator()(const shading::Polished& m) const {
      float r0 = shading::schlick_r0(m.ior);
      float n_dot_e = glm::max(0.0f, glm::dot(n, e));
      float ks = shading::schlick(n_dot_e, r0);
      const glm::vec3 kd = self.material_color(m.texture, m.color, hit);
      glm::vec3 L = (1.0f - ks) * kd * self.scene_.ambient.at(n) +
                    over_lights([&](const Light& light, glm::vec3 l) {
                      float n_dot_l = glm::max(0.0f, glm::dot(n, l));
                      return light.color * (kd * n_dot_l * shading::coupled_diffuse_weight(n_dot_l, n_dot_e, r0) +
                                            ks * phong(n, l, e, m.phong_exponent));
                    });
      return L + ks * reflect_along(ks);
    }

    glm::vec3 operator()(const shading::Emissive& m) const { return m.color; }

    glm::vec3 operator()(const shading::Dielectric& m) const {
      // n faces the incoming ray; entering the medium when the ray meets the outward side.
      float eta = front ? 1.0f / m.ior : m.ior;
      shading::DielectricSplit split = shading::dielectric_split(ray.direction, n, eta, shading::schlick_r0(m.ior));
      glm::vec3 L = split.ks * reflect_along(split.ks);
      if (split.refraction && deeper && weight * split.kt >= kNegligibleWeight)
        L += split.kt * self.trace({p - ng * eps, split.refraction->direction}, depth + 1, weight * split.kt, context);
      if (front) {
        L += over_lights([&](const Light& light, glm::vec3 l) {
          return m.highlight * light.color * phong(n, l, e, m.phong_exponent);
        });
      } else {
        // This ray travelled hit.t inside the medium: Beer-Lambert attenuation per channel.
        L *= glm::exp(-m.extinction * hit.t);
      }
      return L;
    }
  };

  return std::visit(Shade{*this, hit, ray, front, n, ng, e, p, eps, deeper, depth, weight, context, reflected, lit_by},
                    scene_.materials[hit.material]);
}

}  // namespace frameless
