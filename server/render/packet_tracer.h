#pragma once
// Primary rays a packet at a time through Embree's packet interface (rtcIntersectN with the
// coherent flag), then per-ray shading. The width is the process's (embree/packet_width.h: 4, 8
// or 16, chosen per ISA at start); on AVX-512 sixteen gained about 10% on 1,024 crack spheres
// against eight. With full shading the packet's hard shadow rays toward each light go together
// too (WhittedTracer::primary_visibility), then each hit is shaded.
// The still renderer and both interactive engines trace every pixel through this one path, so
// their images agree bit for bit.

#include <cstdint>
#include <glm/vec3.hpp>

#include "render/whitted.h"
#include "scene/camera.h"
#include "scene/scene.h"

namespace frameless {

enum class Shading {
  eyelight,  // one primary ray coloured by |n.v| (as Embree's viewer does): the ray-casting ceiling
  full,      // the Whitted tracer
};

inline const char* to_string(Shading s) { return s == Shading::eyelight ? "eyelight" : "full"; }

// The widest packet: callers size their arrays by it and fill width() of them at a time.
inline constexpr int kPacketSize = 16;

class PacketTracer {
 public:
  PacketTracer(const Scene& scene, const WhittedTracer& tracer);

  // Rays a packet holds: the process's packet width.
  int width() const { return width_; }

  // Traces rays[0..count) (count <= width()) and writes out[0..count).
  // channels, when given (count of them), also get each sample's linear radiance and normal.
  void trace(const Ray* rays, int count, Shading shading, PrimarySample* out, SampleContext& context,
             SampleChannels* channels = nullptr) const;

 private:
  template <int N>
  void trace_packet(const Ray* rays, int count, Shading shading, PrimarySample* out, SampleContext& context,
                    SampleChannels* channels) const;

  const Scene& scene_;
  const WhittedTracer& tracer_;
  int width_;
};

// Pixel colour to the 8-bit value images and the display hold: clamp and round.
inline uint8_t to_byte(float v) { return uint8_t(v <= 0.0f ? 0.0f : v >= 1.0f ? 255.0f : v * 255.0f + 0.5f); }
inline uint32_t pack_rgba8(glm::vec3 c) {
  return uint32_t(to_byte(c.x)) | uint32_t(to_byte(c.y)) << 8 | uint32_t(to_byte(c.z)) << 16 | 0xff000000u;
}

}  // namespace frameless
