// libFuzzer target: the delta decoder (clients and tests decode what a server sends; a hostile
// server must not crash one). A delta that decodes must encode back to one that decodes alike.
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "net/delta.h"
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
    // Geometry survives the round trip bit for bit (compared as bytes: depths may be NaN).
    FRAMELESS_CHECK(back.delta->geometry.has_value() == d.geometry.has_value());
    if (d.geometry) {
      const DeltaGeometry &a = *d.geometry, &b = *back.delta->geometry;
      FRAMELESS_CHECK(a.cameras.size() == b.cameras.size() && a.camera_of == b.camera_of &&
                      a.depth.size() == b.depth.size());
      FRAMELESS_CHECK(a.depth.empty() ||
                      std::memcmp(a.depth.data(), b.depth.data(), a.depth.size() * sizeof(float)) == 0);
      FRAMELESS_CHECK(a.cameras.empty() ||
                      std::memcmp(a.cameras.data(), b.cameras.data(), a.cameras.size() * sizeof(a.cameras[0])) == 0);
    }
  }
  return 0;
}
