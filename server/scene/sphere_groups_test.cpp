#include "scene/sphere_groups.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <random>
#include <string>
#include <vector>

#include "embree/handles.h"
#include "embree/ray_fields.h"
#include "scene/crack_spheres.h"
#include "scene/scene.h"

namespace frameless {
namespace {

// 1003 spheres (the last group has three) in clusters, so that groups overlap and rays start
// inside some of them.
std::vector<glm::vec4> clustered_spheres() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<glm::vec4> s;
  for (int i = 0; i < 1003; ++i) {
    const glm::vec3 cluster = glm::vec3(float(i / 64 % 4), float(i / 256), 0.0f) - 1.5f;
    s.emplace_back(cluster + 0.4f * glm::vec3(u(rng), u(rng), u(rng)), 0.02f + 0.05f * (u(rng) + 1.0f));
  }
  return s;
}

struct TestScene {
  embree::Device device = embree::make_device();
  embree::Scene scene{rtcNewScene(device.get())};
  std::unique_ptr<SphereGroups> groups;
};

// The spheres as Embree's own points, or grouped (with the kernels given).
std::unique_ptr<TestScene> make_scene(const std::vector<glm::vec4>& spheres, bool grouped,
                                      SphereGroups::Kernels kernels = SphereGroups::Kernels::best) {
  auto t = std::make_unique<TestScene>();
  embree::Geometry g;
  if (grouped) {
    t->groups = std::make_unique<SphereGroups>(spheres.data(), spheres.size(), kernels);
    g = embree::Geometry(t->groups->make_geometry(t->device.get()));
  } else {
    g = embree::Geometry(rtcNewGeometry(t->device.get(), RTC_GEOMETRY_TYPE_SPHERE_POINT));
    rtcSetSharedGeometryBuffer(g.get(), RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT4, spheres.data(), 0,
                               sizeof(glm::vec4), spheres.size());
    rtcCommitGeometry(g.get());
  }
  rtcAttachGeometry(t->scene.get(), g.get());
  rtcCommitScene(t->scene.get());
  return t;
}

struct TestRay {
  glm::vec3 origin, direction;
  float tnear, tfar;
};

// Rays from outside toward the clusters, from inside spheres (their back faces), with tnear
// past a first hit, and with a tfar that ends short; directions not unit length.
std::vector<TestRay> test_rays(const std::vector<glm::vec4>& spheres) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<TestRay> rays;
  for (int i = 0; i < 4000; ++i) {
    TestRay r;
    const glm::vec3 target = glm::vec3(1.6f * u(rng), 1.6f * u(rng), 0.5f * u(rng));
    r.origin = i % 4 == 1 ? glm::vec3(spheres[size_t(i) % spheres.size()]) : glm::vec3(4.0f * u(rng), 4.0f * u(rng), 6.0f);
    r.direction = (target - r.origin) * (0.5f + 0.5f * (u(rng) + 1.0f));
    r.tnear = i % 4 == 2 ? 0.3f : 0.0f;
    r.tfar = i % 4 == 3 ? 0.5f : HUGE_VALF;
    rays.push_back(r);
  }
  return rays;
}

RTCRayHit intersect(const TestScene& s, const TestRay& r) {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh = embree::single_ray_hit(r.origin, r.direction, r.tnear, r.tfar);
  rtcIntersect1(s.scene.get(), &context, &rh);
  return rh;
}

TEST(SphereGroups, HitTheSpheresEmbreesOwnPointsHit) {
  const std::vector<glm::vec4> spheres = clustered_spheres();
  const auto own = make_scene(spheres, false), grouped = make_scene(spheres, true);
  ASSERT_EQ(grouped->groups->group_count(), 126u);
  int hits = 0, back_faces = 0;
  for (const TestRay& r : test_rays(spheres)) {
    const RTCRayHit a = intersect(*own, r), b = intersect(*grouped, r);
    ASSERT_EQ(a.hit.geomID == RTC_INVALID_GEOMETRY_ID, b.hit.geomID == RTC_INVALID_GEOMETRY_ID)
        << "origin " << r.origin.x << " " << r.origin.y << " " << r.origin.z << " Embree's t " << a.ray.tfar
        << ", grouped " << b.ray.tfar;
    if (a.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    ++hits;
    // Embree divides by |dir|^2 with a reciprocal estimate: the last bits differ.
    const float tolerance = 2e-5f * std::max(1.0f, a.ray.tfar);
    ASSERT_NEAR(a.ray.tfar, b.ray.tfar, tolerance);
    if (a.hit.primID != b.hit.primID) {
      // Only where two spheres meet the ray at the same distance.
      ASSERT_NEAR(a.ray.tfar, b.ray.tfar, tolerance) << "spheres " << a.hit.primID << " and " << b.hit.primID;
      continue;
    }
    const glm::vec3 na = glm::normalize(glm::vec3(a.hit.Ng_x, a.hit.Ng_y, a.hit.Ng_z));
    const glm::vec3 nb = glm::normalize(glm::vec3(b.hit.Ng_x, b.hit.Ng_y, b.hit.Ng_z));
    EXPECT_GT(glm::dot(na, nb), 0.9999f) << "sphere " << a.hit.primID;
    back_faces += glm::dot(nb, r.direction) > 0.0f;
  }
  EXPECT_GT(hits, 1500) << "the rays must meet the clusters";
  EXPECT_GT(back_faces, 200) << "rays from inside must meet back faces";
}

TEST(SphereGroups, TheAvx2AndBaselineKernelsGiveTheSameBits) {
  if (!__builtin_cpu_supports("avx2")) GTEST_SKIP() << "this processor has no AVX2";
  const std::vector<glm::vec4> spheres = clustered_spheres();
  const auto avx2 = make_scene(spheres, true, SphereGroups::Kernels::avx2);
  const auto baseline = make_scene(spheres, true, SphereGroups::Kernels::baseline);
  int hits = 0;
  for (const TestRay& r : test_rays(spheres)) {
    const RTCRayHit a = intersect(*avx2, r), b = intersect(*baseline, r);
    ASSERT_EQ(a.hit.geomID, b.hit.geomID);
    ASSERT_EQ(a.ray.tfar, b.ray.tfar);
    if (a.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    ++hits;
    ASSERT_EQ(a.hit.primID, b.hit.primID);
    ASSERT_EQ(a.hit.Ng_x, b.hit.Ng_x);
    ASSERT_EQ(a.hit.Ng_y, b.hit.Ng_y);
    ASSERT_EQ(a.hit.Ng_z, b.hit.Ng_z);
  }
  EXPECT_GT(hits, 1500);
}

class SphereGroupKernels : public testing::TestWithParam<SphereGroups::Kernels> {};

TEST_P(SphereGroupKernels, PacketsOfAnyWidthAnswerAsEachRayAlone) {
  // Embree hands a group 1, 4, 8 or 16 rays; across the lanes and one ray at a time are two
  // kernels, which must give the same bits. Lanes left out stay as they were.
  if (GetParam() == SphereGroups::Kernels::avx2 && !__builtin_cpu_supports("avx2"))
    GTEST_SKIP() << "this processor has no AVX2";
  const std::vector<glm::vec4> spheres = clustered_spheres();
  const auto grouped = make_scene(spheres, true, GetParam());
  const std::vector<TestRay> rays = test_rays(spheres);
  std::mt19937 rng(3);
  int compared = 0;
  for (size_t begin = 0; begin + 16 <= rays.size(); begin += 16) {
    alignas(64) int valid[16];
    for (int& v : valid) v = rng() % 4 == 0 ? 0 : -1;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = begin % 32 == 0 ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    RTCRayHit16 p16;
    RTCRayHit8 p8;
    RTCRayHit4 p4;
    RTCRay16 o16;
    for (int i = 0; i < 16; ++i) {
      const TestRay& r = rays[begin + size_t(i)];
      embree::set_hit_lane(p16, i, r.origin, r.direction, r.tnear, r.tfar);
      if (i < 8) embree::set_hit_lane(p8, i, r.origin, r.direction, r.tnear, r.tfar);
      if (i < 4) embree::set_hit_lane(p4, i, r.origin, r.direction, r.tnear, r.tfar);
      embree::set_lane(o16, i, r.origin, r.direction, r.tnear, r.tfar);
    }
    rtcIntersect16(valid, grouped->scene.get(), &context, &p16);
    rtcIntersect8(valid, grouped->scene.get(), &context, &p8);
    rtcIntersect4(valid, grouped->scene.get(), &context, &p4);
    rtcOccluded16(valid, grouped->scene.get(), &context, &o16);
    for (int i = 0; i < 16; ++i) {
      const TestRay& r = rays[begin + size_t(i)];
      if (!valid[i]) {
        EXPECT_EQ(p16.hit.geomID[i], RTC_INVALID_GEOMETRY_ID) << "a lane left out was written";
        EXPECT_EQ(p16.ray.tfar[i], r.tfar);
        EXPECT_EQ(o16.tfar[i], r.tfar);
        continue;
      }
      const RTCRayHit alone = intersect(*grouped, r);
      EXPECT_EQ(p16.hit.geomID[i], alone.hit.geomID) << "lane " << i;
      EXPECT_EQ(p16.ray.tfar[i], alone.ray.tfar) << "lane " << i;
      if (alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
        EXPECT_EQ(p16.hit.primID[i], alone.hit.primID) << "lane " << i;
        EXPECT_EQ(p16.hit.Ng_x[i], alone.hit.Ng_x) << "lane " << i;
        EXPECT_EQ(p16.hit.Ng_z[i], alone.hit.Ng_z) << "lane " << i;
      }
      if (i < 8) {
        EXPECT_EQ(p8.ray.tfar[i], alone.ray.tfar) << "packet of 8, lane " << i;
      }
      if (i < 4) {
        EXPECT_EQ(p4.ray.tfar[i], alone.ray.tfar) << "packet of 4, lane " << i;
      }
      EXPECT_EQ(o16.tfar[i] < 0.0f, alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) << "occlusion of lane " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 2500);
}

INSTANTIATE_TEST_SUITE_P(SphereGroups, SphereGroupKernels,
                         testing::Values(SphereGroups::Kernels::avx2, SphereGroups::Kernels::baseline),
                         [](const testing::TestParamInfo<SphereGroups::Kernels>& info) {
                           return info.param == SphereGroups::Kernels::avx2 ? std::string("Avx2") : std::string("Baseline");
                         });

TEST(SphereGroups, HowMuchOfTheirBoxesTheSpheresFill) {
  // Eight unit spheres touching in a 2x2x2 block: a box of side 4 around them.
  std::vector<glm::vec4> block;
  for (int i = 0; i < 8; ++i) block.emplace_back(float(i & 1) * 2.0f, float(i >> 1 & 1) * 2.0f, float(i >> 2) * 2.0f, 1.0f);
  EXPECT_NEAR(SphereGroups::fill_of_boxes(block.data(), block.size()), 8.0 * 4.18879 / 64.0, 1e-4);
  // The same spread ten times apart: a box of side 22.
  for (glm::vec4& s : block) s = glm::vec4(glm::vec3(s) * 10.0f, 1.0f);
  EXPECT_NEAR(SphereGroups::fill_of_boxes(block.data(), block.size()), 8.0 * 4.18879 / (22.0 * 22.0 * 22.0), 1e-6);
  EXPECT_LT(SphereGroups::fill_of_boxes(block.data(), block.size()), SphereGroups::kLeastFill);
  // A group of one (a set's last) is the sphere in its cube.
  EXPECT_NEAR(SphereGroups::fill_of_boxes(block.data(), 1), 4.18879 / 8.0, 1e-5);
  // The crack's blocks fill their boxes enough to be grouped.
  CrackRecipe recipe;
  recipe.count = 20000;
  const CrackSpheres crack = generate_crack_spheres(recipe);
  EXPECT_GT(SphereGroups::fill_of_boxes(crack.runs[0].spheres.data(), crack.runs[0].spheres.size()),
            SphereGroups::kLeastFill);
}

TEST(SphereGroups, ACrackTracedInGroupsLooksAsWithEmbreesSpheres) {
  // The scene's side: primID is the sphere (its material), the normal is the sphere's.
  CrackRecipe recipe;
  recipe.count = 30000;
  recipe.bins = 4;
  auto build = [&](bool grouped) {
    SceneBuilder builder;
    for (int m = 0; m < 4; ++m) builder.scene().materials.push_back(shading::Diffuse{.color = glm::vec3(0.25f * float(m))});
    CrackSpheres crack = generate_crack_spheres(recipe);
    std::vector<SceneBuilder::SphereRun> runs;
    for (CrackSpheres::Run& run : crack.runs)
      runs.push_back({.spheres = std::move(run.spheres), .material_index = std::move(run.bins), .neighbours_by_eight = grouped});
    builder.add_spheres(std::move(runs), {0, 1, 2, 3});
    return builder.finish();
  };
  const Scene own = build(false), grouped = build(true);
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int hits = 0, misses = 0, materials_seen = 0;
  std::vector<bool> seen(4, false);
  for (int i = 0; i < 3000; ++i) {
    const Ray ray{glm::vec3(3.0f, 2.0f, 2.5f), glm::normalize(glm::vec3(1.3f * u(rng), 1.3f * u(rng), 1.3f * u(rng)) -
                                                                glm::vec3(3.0f, 2.0f, 2.5f))};
    SurfaceHit a, b;
    const bool ha = own.intersect(ray, 0.0f, HUGE_VALF, a), hb = grouped.intersect(ray, 0.0f, HUGE_VALF, b);
    ASSERT_EQ(ha, hb) << "ray " << i;
    misses += !ha;
    if (!ha) continue;
    ++hits;
    ASSERT_NEAR(a.t, b.t, 2e-5f * a.t) << "ray " << i;
    if (glm::dot(a.geometric_normal, b.geometric_normal) < 0.9999f) continue;  // two spheres at one distance
    EXPECT_EQ(a.material, b.material) << "ray " << i;
    EXPECT_EQ(a.object, b.object);
    if (!seen[a.material]) seen[a.material] = true, ++materials_seen;
  }
  EXPECT_GT(hits, 1000);
  EXPECT_GT(misses, 100) << "rays past the block's edges must miss it in both";
  EXPECT_GE(materials_seen, 2) << "the test must see the bins' materials";
}

}  // namespace
}  // namespace frameless
