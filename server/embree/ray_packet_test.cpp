// The packet rule from both sides: packets the project fills are valid in every lane and inert
// where unused, on the process's ISA (FRAMELESS_ISA picks it for a run); the ray loop every
// user geometry shares (splines, isosurfaces) reads and writes only valid lanes.

#include "embree/ray_packet.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "embree/handles.h"
#include "embree/isa.h"
#include "embree/packet_width.h"
#include "embree/user_geometry.h"

namespace frameless::embree {
namespace {

// One triangle covering x, y in [-1, 1] at z = 0, facing +z.
struct OneQuad {
  Device device = make_device();
  Scene scene{rtcNewScene(device.get())};
  float vertices[12] = {-1, -1, 0, 1, -1, 0, 1, 1, 0, -1, 1, 0};
  unsigned indices[6] = {0, 1, 2, 0, 2, 3};
  OneQuad() {
    RTCGeometry g = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices, 0, 12, 4);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices, 0, 12, 2);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene.get(), g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene.get());
  }
};

template <int N>
void every_other_lane_through_embree(const OneQuad& quad) {
  for (unsigned flags : {RTC_INTERSECT_CONTEXT_FLAG_COHERENT, RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT}) {
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTCIntersectContextFlags(flags);
    HitPacket<N> hits;
    ShadowPacket<N> shadows;
    for (int i = 0; i < N; i += 2) {
      // Lanes 0, 4, 8 hit the quad at distance 2 + i; lanes 2, 6, 10 miss it.
      const glm::vec3 origin(i % 4 == 0 ? 0.1f * float(i) / N : 5.0f, 0.0f, 2.0f + float(i));
      hits.set(i, origin, glm::vec3(0.0f, 0.0f, -1.0f), 0.0f, HUGE_VALF);
      shadows.set(i, origin, glm::vec3(0.0f, 0.0f, -1.0f), 0.0f, 100.0f);
    }
    hits.intersect(quad.scene.get(), &context);
    shadows.occluded(quad.scene.get(), &context);
    for (int i = 0; i < N; ++i) {
      if (i % 2) {
        EXPECT_FALSE(hits.active(i));
        EXPECT_FALSE(hits.hit(i)) << N << "-wide, lane " << i << " unused but hit";
        EXPECT_EQ(hits.t_far(i), 0.0f) << N << "-wide, lane " << i << " unused but written";
        EXPECT_FALSE(shadows.blocked(i)) << N << "-wide, lane " << i;
        continue;
      }
      const bool on_quad = i % 4 == 0;
      EXPECT_EQ(hits.hit(i), on_quad) << N << "-wide, lane " << i;
      EXPECT_EQ(shadows.blocked(i), on_quad) << N << "-wide, lane " << i;
      if (on_quad) {
        EXPECT_FLOAT_EQ(hits.t_far(i), 2.0f + float(i)) << N << "-wide, lane " << i;
      }
    }
  }
}

TEST(RayPacket, UnusedLanesAreInertAtEveryWidthOnThisIsa) {
  // Under FRAMELESS_ISA=avx2 a 16-wide packet goes through Embree's stream path, which reads
  // every lane: an uninitialised one aborts there on Debian's build, a real one is traced.
  const OneQuad quad;
  every_other_lane_through_embree<4>(quad);
  every_other_lane_through_embree<8>(quad);
  every_other_lane_through_embree<16>(quad);
}

TEST(RayPacket, APacketAsTracedIsAllValidRaysTheUnsetOnesInert) {
  HitPacket<16> p;
  std::memset(&p.raw(), 0xff, sizeof p.raw());  // what the stack held: NaNs
  p.set(3, glm::vec3(1.0f), glm::vec3(0.0f, 1.0f, 0.0f), 0.0f, 5.0f);
  p.make_unset_lanes_inert();
  EXPECT_TRUE(p.active(3));
  EXPECT_EQ(p.raw().ray.tfar[3], 5.0f);
  for (int i = 0; i < 16; ++i) {
    if (i == 3) continue;
    EXPECT_FALSE(p.active(i));
    EXPECT_FALSE(p.hit(i));
    EXPECT_TRUE(std::isfinite(p.raw().ray.org_x[i]) && std::isfinite(p.raw().ray.dir_z[i]));
    EXPECT_GT(p.raw().ray.tnear[i], p.raw().ray.tfar[i]) << "an inert lane's interval is empty";
    EXPECT_GE(p.raw().ray.tfar[i], 0.0f) << "and is not read as occluded";
  }
}

TEST(PacketWidth, TheChoiceIsAWidthTheDeviceCanTraceAndSaysHowItWasMade) {
  const PacketWidthChoice& c = packet_width_choice();
  EXPECT_TRUE(c.width == 4 || c.width == 8 || c.width == 16) << c.to_string();
  ASSERT_FALSE(c.native.empty()) << c.to_string();
  EXPECT_LE(c.width, 2 * c.native.back()) << c.to_string();
  if (c.source == "measured") {
    ASSERT_FALSE(c.measured.empty());
    for (auto [w, rate] : c.measured) EXPECT_GT(rate, 0.0) << "width " << w;
  }
  // The native widths follow the ISA: 4 always, 8 from AVX, 16 with AVX-512 only.
  const Isa isa = isa_in_use();
  EXPECT_EQ(c.native.front(), 4);
  EXPECT_EQ(std::count(c.native.begin(), c.native.end(), 8) == 1, isa >= Isa::avx) << to_string(isa);
  EXPECT_EQ(std::count(c.native.begin(), c.native.end(), 16) == 1, isa >= Isa::avx512) << to_string(isa);
}

TEST(Isa, NamesRoundTripAndTheCpusIsasAscendFromSse2) {
  for (Isa isa : {Isa::sse2, Isa::sse42, Isa::avx, Isa::avx2, Isa::avx512}) EXPECT_EQ(parse_isa(to_string(isa)), isa);
  EXPECT_FALSE(parse_isa("avx3"));
  EXPECT_FALSE(parse_isa(""));
  const std::vector<Isa> isas = cpu_isas();
  ASSERT_FALSE(isas.empty());
  EXPECT_EQ(isas.front(), Isa::sse2);
  for (size_t i = 1; i < isas.size(); ++i) EXPECT_LT(isas[i - 1], isas[i]);
  EXPECT_LE(isa_in_use(), cpu_isa());
  EXPECT_FALSE(cpu_model().empty());
}

// intersect_each / occluded_each over a packet whose unused lanes are poisoned: the test is
// called for used lanes only, and no byte of an unused lane changes.
template <int N>
void user_loop_touches_only_valid_lanes() {
  using RayHit = typename PacketTypes<N>::RayHit;
  using Ray = typename PacketTypes<N>::Ray;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  alignas(64) int valid[N];
  RayHit rh;
  Ray shadow;
  std::memset(&rh, 0xA5, sizeof rh);  // every field garbage, NaN bit patterns included
  std::memset(&shadow, 0xA5, sizeof shadow);
  for (int i = 0; i < N; ++i) {
    valid[i] = i % 3 == 1 ? 0 : -1;
    if (!valid[i]) {
      rh.ray.org_x[i] = shadow.org_x[i] = nan;
      continue;
    }
    set_hit_lane(rh, i, glm::vec3(float(i), 0.0f, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f), 0.0f, 10.0f);
    set_lane(shadow, i, glm::vec3(float(i), 0.0f, 0.0f), glm::vec3(0.0f, 0.0f, 1.0f), 0.0f, 10.0f);
  }
  const RayHit rh_before = rh;
  const Ray shadow_before = shadow;
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  std::vector<int> called;
  auto test = [&](glm::vec3 o, glm::vec3, float, float, UserHit& h) {
    called.push_back(int(o.x));
    h.t = 1.0f + o.x;
    h.normal = glm::vec3(0.0f, 0.0f, -1.0f);
    return true;
  };
  RTCIntersectFunctionNArguments args{valid, nullptr, 7, &context, reinterpret_cast<RTCRayHitN*>(&rh), N, 3};
  intersect_each(&args, test);
  RTCOccludedFunctionNArguments shadow_args{valid, nullptr, 7, &context, reinterpret_cast<RTCRayN*>(&shadow), N, 3};
  occluded_each(&shadow_args, test);
  std::vector<int> want;
  for (int i = 0; i < N; ++i)
    if (valid[i]) want.push_back(i);
  std::vector<int> both = want;
  both.insert(both.end(), want.begin(), want.end());
  EXPECT_EQ(called, both) << N << "-wide: the test ran for lanes left out";
  for (int i = 0; i < N; ++i) {
    if (valid[i]) {
      EXPECT_EQ(rh.ray.tfar[i], 1.0f + float(i));
      EXPECT_EQ(rh.hit.primID[i], 7u);
      EXPECT_EQ(rh.hit.geomID[i], 3u);
      EXPECT_LT(shadow.tfar[i], 0.0f);
      continue;
    }
    for (size_t field = 0; field < sizeof(RayHit) / (4 * N); ++field)
      EXPECT_EQ(std::memcmp(reinterpret_cast<const char*>(&rh) + (field * N + size_t(i)) * 4,
                            reinterpret_cast<const char*>(&rh_before) + (field * N + size_t(i)) * 4, 4),
                0)
          << N << "-wide: field " << field << " of lane " << i << " left out was written";
    for (size_t field = 0; field < sizeof(Ray) / (4 * N); ++field)
      EXPECT_EQ(std::memcmp(reinterpret_cast<const char*>(&shadow) + (field * N + size_t(i)) * 4,
                            reinterpret_cast<const char*>(&shadow_before) + (field * N + size_t(i)) * 4, 4),
                0)
          << N << "-wide: field " << field << " of lane " << i << " left out was written (occlusion)";
  }
}

TEST(UserGeometryLoop, ReadsAndWritesOnlyValidLanesAtWidths4To16) {
  user_loop_touches_only_valid_lanes<4>();
  user_loop_touches_only_valid_lanes<8>();
  user_loop_touches_only_valid_lanes<16>();
}

}  // namespace
}  // namespace frameless::embree
