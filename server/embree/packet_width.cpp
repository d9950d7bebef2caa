#include "embree/packet_width.h"

#include <embree3/rtcore.h>
#include <fmt/format.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <glm/geometric.hpp>
#include <mutex>
#include <optional>

#include "embree/handles.h"
#include "embree/isa.h"
#include "embree/ray_packet.h"
#include "util/user_error.h"

namespace frameless::embree {
namespace {

std::mutex choice_mutex;
std::optional<PacketWidthChoice> chosen;  // guarded by choice_mutex
std::atomic<int> chosen_width{0};         // chosen->width once chosen

bool is_width(int w) { return w == 4 || w == 8 || w == 16; }

// A lat-long sphere of 64 x 32 quads (4,096 triangles) in front of a pinhole camera: enough
// BVH for packets to pay where they do, small enough to build in about a millisecond.
struct Probe {
  Device device;
  Scene scene;
  std::vector<glm::vec3> vertices;
  std::vector<unsigned> indices;

  Probe() : device(make_device()), scene(rtcNewScene(device.get())) {
    constexpr int kU = 64, kV = 32;
    for (int v = 0; v <= kV; ++v)
      for (int u = 0; u <= kU; ++u) {
        const float theta = float(v) / kV * 3.14159265f, phi = float(u) / kU * 6.2831853f;
        vertices.emplace_back(std::sin(theta) * std::cos(phi), std::cos(theta), std::sin(theta) * std::sin(phi));
      }
    for (int v = 0; v < kV; ++v)
      for (int u = 0; u < kU; ++u) {
        const unsigned a = unsigned(v * (kU + 1) + u), b = a + 1, c = a + kU + 1, d = c + 1;
        indices.insert(indices.end(), {a, b, c, b, d, c});
      }
    RTCGeometry g = rtcNewGeometry(device.get(), RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices.data(), 0, sizeof(glm::vec3),
                               vertices.size());
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices.data(), 0, 3 * sizeof(unsigned),
                               indices.size() / 3);
    rtcCommitGeometry(g);
    rtcAttachGeometry(scene.get(), g);
    rtcReleaseGeometry(g);
    rtcCommitScene(scene.get());
  }

  // Coherent primary rays over a 128 x 128 image in blocks of N (4 x 4, 4 x 2 or 2 x 2), for
  // about `seconds`; M rays per second.
  template <int N>
  double rate(double seconds) const {
    constexpr int kSize = 128, bw = PacketBlock<N>::width, bh = PacketBlock<N>::height;
    RTCIntersectContext context;
    rtcInitIntersectContext(&context);
    context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
    const glm::vec3 eye(0.0f, 0.0f, 2.5f);
    uint64_t rays = 0, hits = 0;
    const auto start = std::chrono::steady_clock::now();
    double elapsed = 0.0;
    do {
      for (int y0 = 0; y0 < kSize; y0 += bh)
        for (int x0 = 0; x0 < kSize; x0 += bw) {
          HitPacket<N> packet;
          for (int i = 0; i < N; ++i) {
            const float x = (float(x0 + i % bw) + 0.5f) / kSize * 2.0f - 1.0f;
            const float y = (float(y0 + i / bw) + 0.5f) / kSize * 2.0f - 1.0f;
            packet.set(i, eye, glm::normalize(glm::vec3(x * 0.5f, y * 0.5f, -1.0f)), 0.0f, HUGE_VALF);
          }
          packet.intersect(scene.get(), &context);
          for (int i = 0; i < N; ++i) hits += packet.hit(i);
        }
      rays += kSize * kSize;
      elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    } while (elapsed < seconds);
    return hits <= rays ? double(rays) / elapsed * 1e-6 : 0.0;
  }
};

PacketWidthChoice measure() {
  PacketWidthChoice c;
  c.native = native_packet_widths();
  const int widest = c.native.empty() ? 4 : c.native.back();
  std::vector<int> candidates;
  for (int w : {4, 8, 16})
    if (w <= 2 * widest) candidates.push_back(w);
  const Probe probe;
  std::vector<double> best(candidates.size(), 0.0);
  // Three interleaved rounds, each width's best kept: a neighbour's burst lowers a round, never
  // raises one.
  for (int round = 0; round < 3; ++round)
    for (size_t k = 0; k < candidates.size(); ++k) {
      const double r = with_packet_width(candidates[k], [&]<int N>() { return probe.rate<N>(0.008); });
      best[k] = std::max(best[k], r);
    }
  size_t pick = 0;
  for (size_t k = 0; k < candidates.size(); ++k) {
    c.measured.emplace_back(candidates[k], best[k]);
    if (best[k] > best[pick]) pick = k;
  }
  c.width = candidates[pick];
  return c;
}

}  // namespace

std::string PacketWidthChoice::to_string() const {
  std::string s = fmt::format("{} rays ({}", width, source);
  for (auto [w, rate] : measured) s += fmt::format("; {}: {:.1f} M rays/s", w, rate);
  return s + ")";
}

std::vector<int> native_packet_widths() {
  const std::string config = device_config();
  RTCDevice device = rtcNewDevice(config.c_str());
  if (!device) return {4};
  std::vector<int> widths;
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY4_SUPPORTED)) widths.push_back(4);
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED)) widths.push_back(8);
  if (rtcGetDeviceProperty(device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED)) widths.push_back(16);
  rtcReleaseDevice(device);
  return widths;
}

void request_packet_width(int width, const std::string& source) {
  if (!is_width(width)) throw UserError(fmt::format("{}: a packet width is 4, 8 or 16, not {}", source, width));
  std::lock_guard lock(choice_mutex);
  if (chosen && (chosen->width != width || chosen->source != source))
    throw UserError(fmt::format("{}: the packet width was already chosen ({})", source, chosen->to_string()));
  PacketWidthChoice c;
  c.width = width;
  c.native = native_packet_widths();
  c.source = source;
  chosen = c;
  chosen_width.store(c.width, std::memory_order_release);
}

const PacketWidthChoice& packet_width_choice() {
  std::lock_guard lock(choice_mutex);
  if (!chosen) {
    if (const char* value = std::getenv("FRAMELESS_PACKET_WIDTH"); value && *value) {
      char* end = nullptr;
      const long w = std::strtol(value, &end, 10);
      if (*end || !is_width(int(w)))
        throw UserError(fmt::format("FRAMELESS_PACKET_WIDTH={}: a packet width is 4, 8 or 16", value));
      PacketWidthChoice c;
      c.width = int(w);
      c.native = native_packet_widths();
      c.source = "FRAMELESS_PACKET_WIDTH";
      chosen = c;
    } else {
      chosen = measure();
    }
    chosen_width.store(chosen->width, std::memory_order_release);
  }
  return *chosen;
}

int packet_width() {
  if (const int w = chosen_width.load(std::memory_order_acquire)) return w;
  return packet_width_choice().width;
}

}  // namespace frameless::embree
