// libFuzzer target: the delta decoder (clients and tests decode what a server sends; a hostile
// server must not crash one). A delta that decodes must encode back to one that decodes alike.
#include <cstddef>
#include <cstdint>
#include <algorithm>
#include <cmath>
#include <cstring>

#include "net/delta.h"
#include "net/geometry_codec.h"
#include "util/check.h"

using namespace frameless::net;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  DecodeResult r = decode_delta(data, size);
  if (!r.delta) {
    FRAMELESS_CHECK(!r.error.empty());
    return 0;
  }
  const Delta& d = *r.delta;
  FRAMELESS_CHECK(d.rgb.size() == raw_payload_bytes(TileGrid(int(d.width), int(d.height), d.tile_size), d.tiles));
  if (d.encoding != Encoding::jpeg) {
    std::vector<uint8_t> again = encode_delta(d);
    DecodeResult back = decode_delta(again.data(), again.size());
    FRAMELESS_CHECK(back.delta && back.delta->rgb == d.rgb && back.delta->tiles == d.tiles);
    // Geometry survives the round trip within the codec's stated error (geometry_codec.h): the
    // cameras bit for bit (compared as bytes: they may be NaN), each pixel's camera, and its depth
    // as s/depth within (kDepthCodeNear + 0.5) / 65535 of the scale s the re-encoding took.
    FRAMELESS_CHECK(back.delta->geometry.has_value() == d.geometry.has_value());
    if (d.geometry) {
      const DeltaGeometry &a = *d.geometry, &b = *back.delta->geometry;
      FRAMELESS_CHECK(a.cameras.size() == b.cameras.size() && a.camera_of == b.camera_of &&
                      a.depth.size() == b.depth.size());
      FRAMELESS_CHECK(a.cameras.empty() ||
                      std::memcmp(a.cameras.data(), b.cameras.data(), a.cameras.size() * sizeof(a.cameras[0])) == 0);
      float scale = HUGE_VALF;
      for (size_t i = 0; i < a.depth.size(); ++i)
        if (a.camera_of[i] != DeltaGeometry::kNoCamera && a.depth[i] > 0.0f) scale = std::min(scale, a.depth[i]);
      // A fuzzed scale at float's ends decodes to depths that do not survive (0, or +infinity as a
      // surface); within them the bound holds.
      const bool in_range = std::isnormal(scale) && scale > 1e-30f && scale < 1e30f;
      for (size_t i = 0; i < a.depth.size(); ++i) {
        if (a.camera_of[i] == DeltaGeometry::kNoCamera) {
          FRAMELESS_CHECK(a.depth[i] == 0.0f && b.depth[i] == 0.0f);
        } else if (std::isinf(a.depth[i])) {
          FRAMELESS_CHECK(std::isinf(b.depth[i]));
        } else if (in_range && a.depth[i] > 0.0f && std::isfinite(b.depth[i])) {
          const double error = std::abs(double(scale) / b.depth[i] - double(scale) / a.depth[i]);
          FRAMELESS_CHECK(error <= (kDepthCodeNear + 0.5) / double(kMaxDepthCode) * 1.001 + 1e-6);
        }
      }
    }
  }
  return 0;
}
