#pragma once
// Deltas, the binary server-to-client message of proto/PROTOCOL.md: a header, the changed
// tiles' indices, and their RGB8 pixels raw, in one zstd frame, or as one JPEG atlas.

#include <array>
#include <cstdint>
#include <iterator>
#include <optional>
#include <string>
#include <vector>

#include "net/tiles.h"

namespace frameless::net {

// The one table of encodings: the wire byte is the index, the name is the protocol's. The
// hello's list, message checks, the decoder's bounds, the metrics and the page's menu (filled
// from the hello) all come from it.
enum class Encoding : uint8_t { raw = 0, zstd = 1, jpeg = 2 };
inline constexpr Encoding kEncodings[] = {Encoding::raw, Encoding::zstd, Encoding::jpeg};
inline constexpr const char* kEncodingNames[] = {"raw", "zstd", "jpeg"};
inline constexpr size_t kEncodingCount = std::size(kEncodings);
static_assert(std::size(kEncodingNames) == kEncodingCount);
const char* to_string(Encoding e);
std::optional<Encoding> encoding_from_string(const std::string& name);
std::vector<std::string> encoding_names();

inline constexpr size_t kDeltaHeaderBytes = 60;
inline constexpr uint8_t kDeltaHasGeometry = 1;  // header byte 5, the flags
// The most a delta's payload may decode to: a whole 3840x2160 image is 24 MiB.
inline constexpr size_t kMaxDecodedBytes = size_t(256) << 20;

// Geometry, which a client asks for to warp what it shows to its newest camera
// (PROTOCOL.md, "geometry"): per pixel the depth of its last traced sample along the ray of
// the camera it was traced with, and which camera of the delta's table that was. On the wire
// it is compact (geometry_codec.h): depth quantised, predicted, compressed.
struct DeltaGeometry {
  // eye, then the ray direction at image position (0, 0), then the steps of one pixel right
  // and down: 12 floats, as Camera::top_left/right/down.
  std::vector<std::array<float, 12>> cameras;
  std::vector<float> depth;        // per pixel of the tiles in turn; +infinity: the background
  std::vector<uint8_t> camera_of;  // per pixel: an index into cameras, or kNoCamera
  static constexpr uint8_t kNoCamera = 255;
  static constexpr size_t kMaxCameras = 255;
};

// What one client is sent: its encoding, its JPEG quality, and whether it wants geometry; and
// whether it takes JPEG while the camera moves on a link too slow for its encoding (then each
// tile again in its own once the camera holds still). The last is the client's policy, not
// part of what a delta is built from.
struct DeltaFormat {
  Encoding encoding = Encoding::raw;
  int jpeg_quality = 80;
  bool geometry = false;
  bool lossy_while_moving = false;
  bool operator==(const DeltaFormat&) const = default;
};

struct Delta {
  Encoding encoding = Encoding::raw;
  uint32_t sequence = 0;
  uint32_t camera_sequence = 0;  // the newest camera the tiles reflect (the client's own seq)
  double camera_client_time = 0.0;
  uint32_t oldest_camera_sequence = 0;  // the oldest camera any pixel of the tiles reflects
  double oldest_camera_client_time = 0.0;
  double server_time_ms = 0.0;
  uint32_t width = 0, height = 0;
  uint16_t tile_size = kTileSize;
  std::vector<uint32_t> tiles;  // ascending
  std::vector<uint8_t> rgb;     // the raw payload: each tile's pixels in turn, RGB8
  std::optional<DeltaGeometry> geometry;
};

// Encodes the delta; jpeg_quality in [1, 100] for the jpeg encoding.
std::vector<uint8_t> encode_delta(const Delta& delta, int jpeg_quality = 80);

// Decodes a delta (the payload back to raw RGB8), or says what is wrong with it.
struct DecodeResult {
  std::optional<Delta> delta;
  std::string error;
};
DecodeResult decode_delta(const uint8_t* data, size_t size);

// The raw payload size of a set of tiles.
size_t raw_payload_bytes(const TileGrid& grid, const std::vector<uint32_t>& tiles);

}  // namespace frameless::net
