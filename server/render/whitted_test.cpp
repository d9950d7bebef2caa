#include "render/whitted.h"

#include <gtest/gtest.h>

#include <fstream>
#include <glm/geometric.hpp>

#include "render/packet_tracer.h"
#include "render/still.h"
#include "formats/scene_file.h"

namespace frameless {
namespace {

// One sphere of material m at the origin, one point light, black background, no ambient.
Scene one_sphere(shading::Material m, glm::vec3 light, float radius = 1.0f) {
  SceneBuilder b;
  b.scene().materials.push_back(m);
  b.scene().lights.push_back({.position = light, .color = glm::vec3(1.0f)});
  b.add_spheres({glm::vec4(0, 0, 0, radius)}, 0);
  return b.finish();
}

TEST(PacketTracer, FullShadingInPacketsIsEachRayTracedAlone) {
  // The packet tracer traces a packet's shadow rays toward each light together where they are
  // hard (WhittedTracer::primary_visibility; HardShadows.* check those against single rays):
  // each ray alone in its packet must get the same sample and trace as many rays. (Not against
  // trace_primary: Embree's single and packet kernels differ in a hit's last bits.) Scenes:
  // glass (hits inside a dielectric ask no light), moving spheres under three lights with hard
  // shadows, and with soft shadows (traced hit by hit).
  for (const char* shadows : {"", "hard", "approximate"}) {
    const std::string method = shadows;
    std::ifstream in(std::string(FRAMELESS_SOURCE_DIR) + (method.empty() ? "/scenes/materials.json" : "/scenes/bouncing.json"));
    nlohmann::json doc = nlohmann::json::parse(in);
    if (!method.empty()) {
      doc["shadows"] = {{"method", method}};
      doc["lights"].push_back({{"type", "point"}, {"position", {2.5, 6, 3}}, {"color", {0.5, 0.5, 0.5}}});
      doc["lights"].push_back({{"type", "point"}, {"position", {0, -3, 0}}, {"color", {0.5, 0.5, 0.5}}});
    }
    const Scene scene = load_scene_json(doc, "scene", std::string(FRAMELESS_SOURCE_DIR) + "/scenes");
    WhittedTracer tracer(scene);
    PacketTracer packets(scene, tracer);
    const int w = 64, h = 40;
    Camera camera(scene.camera, w, h);
    SampleContext together, alone;
    together.state.time = alone.state.time = 0.3f;
    int hits = 0;
    for (int first = 0; first < w * h; first += packets.width()) {
      Ray rays[kPacketSize];
      PrimarySample samples[kPacketSize];
      const int count = std::min(packets.width(), w * h - first);
      for (int i = 0; i < count; ++i) rays[i] = camera.ray(float((first + i) % w) + 0.5f, float((first + i) / w) + 0.5f);
      packets.trace(rays, count, Shading::full, samples, together);
      for (int i = 0; i < count; ++i) {
        PrimarySample want;
        packets.trace(&rays[i], 1, Shading::full, &want, alone);
        ASSERT_EQ(samples[i].color, want.color) << method << " pixel " << first + i;
        ASSERT_EQ(samples[i].depth, want.depth) << method << " pixel " << first + i;
        ASSERT_EQ(samples[i].object, want.object) << method << " pixel " << first + i;
        hits += want.object != UINT32_MAX;
      }
    }
    EXPECT_GT(hits, w * h / 2) << method;
    EXPECT_EQ(together.counts.shadow, alone.counts.shadow) << method;
    EXPECT_EQ(together.counts.secondary, alone.counts.secondary) << method;
    EXPECT_GT(together.counts.shadow, uint64_t(w * h / 2)) << method;
  }
}

TEST(Whitted, DiffuseSphereFollowsLambertsCosineLawAndIsBlackPastTheTerminator) {
  const glm::vec3 kd(0.9f, 0.6f, 0.3f);
  const glm::vec3 light(10, 0, 0);  // side-lit: half the visible sphere is past the terminator
  Scene scene = one_sphere(shading::Diffuse{kd}, light);
  CameraSpec cam{.eye = {0, 0, 5}, .look_at = {0, 0, 0}, .up = {0, 1, 0}, .fov_degrees = 30};
  const int size = 64;
  Camera camera(cam, size, size);
  WhittedTracer tracer(scene);
  int lit = 0, dark = 0;
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      Ray ray = camera.ray(x + 0.5f, y + 0.5f);
      SampleContext context;
      PrimarySample s = tracer.trace_primary(ray, context);
      // Analytic hit and normal of the unit sphere.
      float b = glm::dot(ray.origin, ray.direction), c = glm::dot(ray.origin, ray.origin) - 1.0f;
      float disc = b * b - c;
      if (disc < 1e-3f) continue;  // skip the silhouette's edge pixels
      glm::vec3 p = ray.origin + (-b - std::sqrt(disc)) * ray.direction;
      glm::vec3 n = glm::normalize(p);
      float cosine = glm::dot(n, glm::normalize(light - p));
      glm::vec3 want = kd * std::max(0.0f, cosine);
      for (int i = 0; i < 3; ++i) ASSERT_NEAR(s.color[i], want[i], 2e-3f) << "pixel " << x << "," << y;
      if (cosine > 0.05f) ++lit;
      if (cosine < 0.0f) {
        ++dark;
        EXPECT_EQ(s.color, glm::vec3(0.0f)) << "past the terminator at " << x << "," << y;
      }
    }
  }
  EXPECT_GT(lit, 200);
  EXPECT_GT(dark, 200);
}

TEST(Whitted, BeerLambertAttenuationThroughAGlassSphere) {
  // An index of 1 bends nothing and reflects nothing at normal incidence, so a ray through the
  // centre crosses 2r of medium and comes out with exp(-sigma 2r) of the background.
  const glm::vec3 sigma(0.1f, 0.5f, 1.0f);
  const float radius = 1.5f;
  SceneBuilder b;
  b.scene().materials.push_back(shading::Dielectric{.ior = 1.0f, .extinction = sigma, .highlight = glm::vec3(0)});
  b.scene().background.color = glm::vec3(1.0f);
  b.add_spheres({glm::vec4(0, 0, 0, radius)}, 0);
  Scene scene = b.finish();
  WhittedTracer tracer(scene);
  SampleContext context;
  PrimarySample s = tracer.trace_primary({{0, 0, 10}, {0, 0, -1}}, context);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(s.color[i], std::exp(-sigma[i] * 2 * radius), 1e-4f) << "channel " << i;
  EXPECT_EQ(context.counts.primary, 1u);
  EXPECT_EQ(context.counts.secondary, 2u) << "one ray inside, one leaving";
}

TEST(Whitted, MetalMirrorsTheBackgroundScaledByItsColour) {
  SceneBuilder b;
  b.scene().materials.push_back(shading::Metal{.color = glm::vec3(0.5f, 0.25f, 1.0f)});
  b.scene().background.color = glm::vec3(0.8f);
  b.add_spheres({glm::vec4(0, 0, 0, 1)}, 0);
  Scene scene = b.finish();
  SampleContext context;
  PrimarySample s = WhittedTracer(scene).trace_primary({{0, 0, 5}, {0, 0, -1}}, context);
  EXPECT_NEAR(s.color.x, 0.4f, 1e-5f);
  EXPECT_NEAR(s.color.y, 0.2f, 1e-5f);
  EXPECT_NEAR(s.color.z, 0.8f, 1e-5f);
}

TEST(Whitted, ClearGlassConservesEnergy) {
  // No absorption and a uniform white background: every path ends in the background and
  // ks + kt = 1 at every interface, so each pixel sums to 1 up to the cut-off of negligible rays.
  SceneBuilder b;
  b.scene().materials.push_back(shading::Dielectric{.ior = 1.5f, .highlight = glm::vec3(0)});
  b.scene().background.color = glm::vec3(1.0f);
  b.scene().settings.max_depth = 20;
  b.add_spheres({glm::vec4(0, 0, 0, 1)}, 0);
  Scene scene = b.finish();
  WhittedTracer tracer(scene);
  for (float x : {0.0f, 0.3f, 0.6f, 0.9f, 0.99f}) {
    SampleContext context;
    PrimarySample s = tracer.trace_primary({{x, 0, 5}, {0, 0, -1}}, context);
    EXPECT_NEAR(s.color.x, 1.0f, 0.01f) << "ray at x = " << x;
    EXPECT_GE(context.counts.secondary, 2u);
  }
}

TEST(Whitted, HardShadowsAreZeroOrOne) {
  // A small sphere between a floor and the light: floor points below it are exactly unlit.
  SceneBuilder b;
  b.scene().materials.push_back(shading::Diffuse{glm::vec3(1.0f)});
  b.scene().lights.push_back({.position = {0, 10, 0}});
  b.add_spheres({glm::vec4(0, 2, 0, 0.5f)}, 0);
  b.add_triangles({{-5, 0, -5}, {5, 0, -5}, {5, 0, 5}, {-5, 0, 5}}, {{0, 2, 1}, {0, 3, 2}}, {}, 0);
  Scene scene = b.finish();
  WhittedTracer tracer(scene);
  SampleContext context;
  EXPECT_EQ(tracer.trace_primary({{0, 1, 0.01f}, {0, -1, 0}}, context).color, glm::vec3(0.0f));
  EXPECT_NEAR(tracer.trace_primary({{3, 1, 0}, {0, -1, 0}}, context).color.x,
              glm::dot(glm::vec3(0, 1, 0), glm::normalize(glm::vec3(-3, 10, 0))), 1e-4f);
}

}  // namespace
}  // namespace frameless
