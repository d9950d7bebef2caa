#include "scene/sphere_groups.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>
#include <glm/geometric.hpp>
#include <random>
#include <string>
#include <vector>

#include "embree/handles.h"
#include "embree/ray_fields.h"
#include "embree/ray_packet.h"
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

// Packets of N rays through Embree, made by the packet rule's helpers (embree/ray_packet.h): a
// quarter of the lanes left out (inert), the rest compared with each ray alone. On AVX2 Embree
// traces a 16-wide packet through its stream path, which reads every lane whatever the mask.
template <int N>
int packets_answer_as_each_ray_alone(const TestScene& grouped, const std::vector<TestRay>& rays) {
  std::mt19937 rng(3);
  int compared = 0;
  for (size_t begin = 0; begin + N <= rays.size(); begin += N) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = begin / N % 2 == 0 ? RTC_INTERSECT_CONTEXT_FLAG_COHERENT : RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT;
    embree::HitPacket<N> hits;
    embree::ShadowPacket<N> shadows;
    for (int i = 0; i < N; ++i) {
      if (rng() % 4 == 0) continue;
      const TestRay& r = rays[begin + size_t(i)];
      hits.set(i, r.origin, r.direction, r.tnear, r.tfar);
      shadows.set(i, r.origin, r.direction, r.tnear, r.tfar);
    }
    hits.make_unset_lanes_inert();
    shadows.make_unset_lanes_inert();
    const embree::HitPacket<N> hits_before = hits;
    const embree::ShadowPacket<N> shadows_before = shadows;
    hits.intersect(grouped.scene.get(), &context);
    shadows.occluded(grouped.scene.get(), &context);
    for (int i = 0; i < N; ++i) {
      if (!hits.active(i)) {
        EXPECT_FALSE(hits.hit(i)) << N << "-wide, lane " << i << ": a lane left out was written";
        EXPECT_EQ(hits.t_far(i), hits_before.t_far(i)) << N << "-wide, lane " << i;
        EXPECT_FALSE(shadows.blocked(i)) << N << "-wide, lane " << i;
        EXPECT_EQ(shadows.raw().tfar[i], shadows_before.raw().tfar[i]) << N << "-wide, lane " << i;
        continue;
      }
      const RTCRayHit alone = intersect(grouped, rays[begin + size_t(i)]);
      EXPECT_EQ(hits.geom_id(i), alone.hit.geomID) << N << "-wide, lane " << i;
      EXPECT_EQ(hits.t_far(i), alone.ray.tfar) << N << "-wide, lane " << i;
      if (alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
        const RTCHit h = hits.hit_record(i);
        EXPECT_EQ(h.primID, alone.hit.primID) << N << "-wide, lane " << i;
        EXPECT_EQ(h.Ng_x, alone.hit.Ng_x) << N << "-wide, lane " << i;
        EXPECT_EQ(h.Ng_z, alone.hit.Ng_z) << N << "-wide, lane " << i;
      }
      EXPECT_EQ(shadows.blocked(i), alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) << N << "-wide occlusion of lane " << i;
      ++compared;
    }
  }
  return compared;
}

TEST_P(SphereGroupKernels, PacketsOfAnyWidthAnswerAsEachRayAlone) {
  // Embree hands a group 1, 4, 8 or 16 rays; across the lanes and one ray at a time are two
  // kernels, which must give the same bits. Lanes left out stay as they were.
  if (GetParam() == SphereGroups::Kernels::avx2 && !__builtin_cpu_supports("avx2"))
    GTEST_SKIP() << "this processor has no AVX2";
  const std::vector<glm::vec4> spheres = clustered_spheres();
  const auto grouped = make_scene(spheres, true, GetParam());
  const std::vector<TestRay> rays = test_rays(spheres);
  EXPECT_GT(packets_answer_as_each_ray_alone<4>(*grouped, rays), 2500);
  EXPECT_GT(packets_answer_as_each_ray_alone<8>(*grouped, rays), 2500);
  EXPECT_GT(packets_answer_as_each_ray_alone<16>(*grouped, rays), 2500);
}

// The kernels called directly, as Embree calls them, with every lane the mask leaves out
// poisoned (NaN origins and directions, garbage tnear, tfar and ids): over every group, each
// used lane must end with the answer of its ray alone, and no byte of an unused lane may change.
template <int N>
void poisoned_lanes_are_neither_read_nor_written(const SphereGroups& groups, const TestScene& scene,
                                                 const std::vector<TestRay>& rays) {
  using RayHit = std::conditional_t<N == 1, RTCRayHit, typename embree::PacketTypes<N == 1 ? 4 : N>::RayHit>;
  using Ray = std::conditional_t<N == 1, RTCRay, typename embree::PacketTypes<N == 1 ? 4 : N>::Ray>;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::mt19937 rng(N);
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  int compared = 0;
  for (size_t begin = 0; begin + N <= rays.size() && begin < 1600; begin += N) {
    alignas(64) int valid[N];
    RayHit rh;
    Ray occluded;
    auto* ray = reinterpret_cast<RTCRayN*>(&rh);
    auto* hit = RTCRayHitN_HitN(reinterpret_cast<RTCRayHitN*>(&rh), N);
    auto* shadow = reinterpret_cast<RTCRayN*>(&occluded);
    for (int i = 0; i < N; ++i) {
      valid[i] = (N == 1 || rng() % 3 != 0) ? -1 : 0;
      const TestRay& r = rays[begin + size_t(i)];
      const bool on = valid[i] != 0;
      for (RTCRayN* target : {ray, shadow}) {
        RTCRayN_org_x(target, N, i) = on ? r.origin.x : nan;
        RTCRayN_org_y(target, N, i) = on ? r.origin.y : nan;
        RTCRayN_org_z(target, N, i) = on ? r.origin.z : 1e30f;
        RTCRayN_dir_x(target, N, i) = on ? r.direction.x : nan;
        RTCRayN_dir_y(target, N, i) = on ? r.direction.y : 0.0f;
        RTCRayN_dir_z(target, N, i) = on ? r.direction.z : nan;
        RTCRayN_tnear(target, N, i) = on ? r.tnear : -7.0f;
        RTCRayN_tfar(target, N, i) = on ? r.tfar : nan;
        RTCRayN_id(target, N, i) = on ? unsigned(i) : 0xdeadbeefu;
      }
      RTCHitN_geomID(hit, N, i) = on ? RTC_INVALID_GEOMETRY_ID : 0xbadu;
      RTCHitN_primID(hit, N, i) = 0xbadu;
    }
    const RayHit rh_before = rh;
    const Ray occluded_before = occluded;
    const SphereGroups::Callbacks callbacks = groups.callbacks();
    for (unsigned g = 0; g < groups.group_count(); ++g) {
      RTCIntersectFunctionNArguments args{valid, const_cast<SphereGroups*>(&groups), g, &context,
                                          reinterpret_cast<RTCRayHitN*>(&rh), N, 0};
      callbacks.intersect(&args);
      RTCOccludedFunctionNArguments shadow_args{valid, const_cast<SphereGroups*>(&groups), g, &context, shadow, N, 0};
      callbacks.occluded(&shadow_args);
    }
    for (int i = 0; i < N; ++i) {
      if (!valid[i]) continue;
      const RTCRayHit alone = intersect(scene, rays[begin + size_t(i)]);
      EXPECT_EQ(RTCRayN_tfar(ray, N, i), alone.ray.tfar) << N << "-wide, lane " << i;
      if (alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
        EXPECT_EQ(RTCHitN_primID(hit, N, i), alone.hit.primID) << N << "-wide, lane " << i;
      }
      EXPECT_EQ(RTCRayN_tfar(shadow, N, i) < 0.0f, alone.hit.geomID != RTC_INVALID_GEOMETRY_ID) << N << "-wide, lane " << i;
      ++compared;
    }
    // Byte for byte: every field of every lane left out (a field's lanes are N apart in SOA).
    auto lane_bytes_equal = [&](const void* a, const void* b, size_t size, int lane) {
      for (size_t field = 0; field < size / (4 * N); ++field)
        if (std::memcmp(static_cast<const char*>(a) + (field * N + size_t(lane)) * 4,
                        static_cast<const char*>(b) + (field * N + size_t(lane)) * 4, 4) != 0)
          return false;
      return true;
    };
    for (int i = 0; i < N; ++i)
      if (!valid[i]) {
        EXPECT_TRUE(lane_bytes_equal(&rh, &rh_before, sizeof(RayHit), i)) << N << "-wide: lane " << i << " left out was written";
        EXPECT_TRUE(lane_bytes_equal(&occluded, &occluded_before, sizeof(Ray), i)) << N << "-wide: lane " << i << " (occlusion)";
      }
  }
  EXPECT_GT(compared, N == 1 ? 500 : 600) << N;
}

TEST_P(SphereGroupKernels, LanesLeftOutAreNeitherReadNorWrittenAtAnyWidth) {
  if (GetParam() == SphereGroups::Kernels::avx2 && !__builtin_cpu_supports("avx2"))
    GTEST_SKIP() << "this processor has no AVX2";
  const std::vector<glm::vec4> spheres = clustered_spheres();
  const auto grouped = make_scene(spheres, true, GetParam());
  const std::vector<TestRay> rays = test_rays(spheres);
  poisoned_lanes_are_neither_read_nor_written<1>(*grouped->groups, *grouped, rays);
  poisoned_lanes_are_neither_read_nor_written<4>(*grouped->groups, *grouped, rays);
  poisoned_lanes_are_neither_read_nor_written<8>(*grouped->groups, *grouped, rays);
  poisoned_lanes_are_neither_read_nor_written<16>(*grouped->groups, *grouped, rays);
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
