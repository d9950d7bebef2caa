#include "net/geometry_codec.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "util/check.h"
#include "net/wire_bytes.h"
#include "util/zstd_contexts.h"

namespace frameless::net {
namespace {

uint16_t zigzag(int32_t r) { return uint16_t(r >= 0 ? 2 * r : -2 * r - 1); }
int32_t unzigzag(uint16_t z) { return (z & 1) ? -int32_t(z >> 1) - 1 : int32_t(z >> 1); }

// The codes of the tile just coded, when it is the left neighbour of the next one: tiles in a
// row continue each other's surfaces.
struct LeftTile {
  const uint16_t* codes = nullptr;  // null: the previous tile is not the left neighbour
  int w = 0;
};

// The prediction of code (x, y) of a w-wide tile from the reconstructed codes before it, each
// exact on a plane: inside the tile left + above - above-left, where the left column reads the
// left neighbour's last one; along the first row the line through the two codes before; down
// the first column without a left neighbour the line through the two above; clamped to the
// codes' range. Only a row's first tile pays for its corner.
int32_t predicted(const uint16_t* codes, int x, int y, int w, const LeftTile& left_tile) {
  auto at = [&](int cx, int cy) {
    return int32_t(cx >= 0 ? codes[cy * w + cx] : left_tile.codes[cy * left_tile.w + left_tile.w + cx]);
  };
  const int min_x = left_tile.codes ? -std::min(left_tile.w, 2) : 0;  // how far left codes exist
  int32_t p = 0;
  if (x - 1 >= min_x && y > 0) p = at(x - 1, y) + at(x, y - 1) - at(x - 1, y - 1);
  else if (x - 2 >= min_x) p = 2 * at(x - 1, y) - at(x - 2, y);
  else if (y > 1) p = 2 * at(x, y - 1) - at(x, y - 2);
  else if (x - 1 >= min_x) p = at(x - 1, y);
  else if (y > 0) p = at(x, y - 1);
  return std::clamp(p, 0, int32_t(kMaxDepthCode));
}

// The tile before tiles[k] in the list, when it is tiles[k]'s left neighbour (of the same
// height: the same row).
LeftTile left_tile_of(const TileGrid& grid, const std::vector<uint32_t>& tiles, size_t k,
                      const std::vector<uint16_t>& previous) {
  if (k == 0 || tiles[k - 1] + 1 != tiles[k] || int(tiles[k]) % grid.tiles_x == 0) return {};
  return {previous.data(), grid.tile_width(int(tiles[k - 1]))};
}

// The code a residual reconstructs: for a surface pixel the prediction plus the residual's
// steps, kept in [1, 65535]; for any other pixel the prediction itself (its depth comes from
// its kind; what it leaves is the surface continued, for its neighbours' predictions).
uint16_t reconstructed(int32_t prediction, int32_t residual, bool surface) {
  if (!surface) return uint16_t(prediction);
  return uint16_t(std::clamp(prediction + residual * (2 * kDepthCodeNear + 1), 1, int32_t(kMaxDepthCode)));
}

constexpr size_t kRunBytes = 4;  // camera index, kind (0 surface, 1 background), run length (uint16, >= 1)
constexpr uint8_t kSurface = 0, kBackground = 1;

}  // namespace

double exact_code(float depth, float scale) {
  return std::clamp(double(kMaxDepthCode) * double(scale) / double(depth), 1.0, double(kMaxDepthCode));
}

float depth_of_code(uint16_t code, float scale) {
  if (code == 0) return std::numeric_limits<float>::infinity();
  return float(double(scale) * double(kMaxDepthCode) / double(code));
}

std::vector<uint8_t> encode_geometry(const DeltaGeometry& g, const TileGrid& grid, const std::vector<uint32_t>& tiles) {
  const size_t pixels = g.depth.size();
  FRAMELESS_CHECK(g.camera_of.size() == pixels && g.cameras.size() <= DeltaGeometry::kMaxCameras);
  // The scale: the nearest depth among the pixels that have one, so every code is in range.
  float scale = std::numeric_limits<float>::infinity();
  for (size_t i = 0; i < pixels; ++i)
    if (g.camera_of[i] != DeltaGeometry::kNoCamera && g.depth[i] > 0.0f) scale = std::min(scale, g.depth[i]);
  if (!(scale < std::numeric_limits<float>::infinity())) scale = 1.0f;

  std::vector<uint8_t> content(2 * pixels);
  uint8_t* low = content.data();
  uint8_t* high = content.data() + pixels;
  auto kind_of = [&](size_t p) {
    return g.camera_of[p] != DeltaGeometry::kNoCamera && std::isinf(g.depth[p]) ? kBackground : kSurface;
  };
  auto is_surface = [&](size_t p) { return g.camera_of[p] != DeltaGeometry::kNoCamera && !std::isinf(g.depth[p]); };
  std::vector<uint16_t> codes, previous;
  size_t offset = 0;
  for (size_t k = 0; k < tiles.size(); ++k) {
    const uint32_t t = tiles[k];
    const int w = grid.tile_width(int(t)), h = grid.tile_height(int(t));
    const LeftTile left = left_tile_of(grid, tiles, k, previous);
    codes.assign(size_t(w) * size_t(h), 0);
    // Near-lossless DPCM (as JPEG-LS's NEAR): the residual is quantised in steps of
    // 2 kDepthCodeNear + 1 against the prediction from reconstructed codes, so the encoder
    // predicts from exactly what the decoder will have, and every code is off the exact one by
    // kDepthCodeNear + 0.5 at most.
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t i = size_t(y * w + x), p = offset + i;
        const int32_t prediction = predicted(codes.data(), x, y, w, left);
        int32_t residual = 0;
        if (is_surface(p)) {
          // Against the code unrounded: on a plane the reconstructed codes' errors then stay
          // where they are instead of wandering with each code's rounding.
          const double error = exact_code(g.depth[p], scale) - double(prediction);
          const double step = 2 * kDepthCodeNear + 1;
          residual = int32_t(error >= 0 ? std::floor((error + kDepthCodeNear + 0.5) / step)
                                        : -std::floor((-error + kDepthCodeNear + 0.5) / step));
        }
        codes[i] = reconstructed(prediction, residual, is_surface(p));
        const uint16_t z = zigzag(residual);
        low[p] = uint8_t(z);
        high[p] = uint8_t(z >> 8);
      }
    offset += codes.size();
    previous.swap(codes);
  }
  FRAMELESS_CHECK(offset == pixels);
  for (size_t i = 0; i < pixels;) {
    size_t run = 1;
    while (i + run < pixels && run < 65535 && g.camera_of[i + run] == g.camera_of[i] && kind_of(i + run) == kind_of(i))
      ++run;
    put_le<uint8_t>(content, g.camera_of[i]);
    put_le<uint8_t>(content, kind_of(i));
    put_le<uint16_t>(content, uint16_t(run));
    i += run;
  }

  std::vector<uint8_t> out;
  put_le<uint32_t>(out, uint32_t(g.cameras.size()));
  for (const auto& c : g.cameras)
    for (float f : c) put_le<float>(out, f);
  put_le<float>(out, scale);
  const size_t base = out.size();
  out.resize(base + ZSTD_compressBound(content.size()));
  const size_t n = ZSTD_compressCCtx(ZstdCompressor::of_this_thread(), out.data() + base, out.size() - base,
                                     content.data(), content.size(), 1);
  FRAMELESS_CHECK(!ZSTD_isError(n));
  out.resize(base + n);
  return out;
}

std::optional<std::string> decode_geometry(const uint8_t* data, size_t size, const TileGrid& grid,
                                           const std::vector<uint32_t>& tiles, DeltaGeometry& g) {
  size_t pixels = 0;
  for (uint32_t t : tiles) pixels += size_t(grid.tile_width(int(t))) * size_t(grid.tile_height(int(t)));
  if (size < 4) return "geometry shorter than its camera count";
  const uint32_t cameras = get_le<uint32_t>(data);
  if (cameras > DeltaGeometry::kMaxCameras) return "more than 255 geometry cameras";
  const size_t fixed = 4 + 48 * size_t(cameras) + 4;
  if (size < fixed) return "geometry shorter than its cameras and scale";
  g.cameras.resize(cameras);
  const uint8_t* p = data + 4;
  for (auto& c : g.cameras)
    for (float& f : c) f = get_le<float>(p), p += 4;
  const float scale = get_le<float>(p);
  if (!(scale > 0.0f) || !std::isfinite(scale)) return "geometry depth scale not a positive number";
  p += 4;
  // The frame must say its content size, and that must be the planes and whole runs, no more
  // than one run a pixel: a frame claiming more is refused before anything is allocated.
  const size_t frame = size - fixed;
  const unsigned long long content_size = ZSTD_getFrameContentSize(p, frame);
  if (content_size == ZSTD_CONTENTSIZE_UNKNOWN || content_size == ZSTD_CONTENTSIZE_ERROR)
    return "geometry is not a zstd frame with its content size";
  if (content_size < 2 * pixels || (content_size - 2 * pixels) % kRunBytes != 0 ||
      content_size > 2 * pixels + kRunBytes * pixels)
    return "geometry content size does not match the tiles";
  std::vector<uint8_t> content(static_cast<size_t>(content_size));
  const size_t got = ZSTD_decompressDCtx(ZstdDecompressor::of_this_thread(), content.data(), content.size(), p, frame);
  if (ZSTD_isError(got) || got != content.size()) return "geometry frame does not decompress";

  g.camera_of.clear();
  g.camera_of.reserve(pixels);
  std::vector<uint8_t> kinds;
  kinds.reserve(pixels);
  for (size_t r = 2 * pixels; r < content.size(); r += kRunBytes) {
    const uint8_t camera = content[r], kind = content[r + 1];
    const uint16_t run = get_le<uint16_t>(&content[r + 2]);
    if (run == 0) return "a geometry camera run of length 0";
    if (camera != DeltaGeometry::kNoCamera && camera >= cameras) return "geometry camera index out of range";
    if (kind > kBackground || (kind == kBackground && camera == DeltaGeometry::kNoCamera))
      return "a geometry run of an unknown kind";
    if (g.camera_of.size() + run > pixels) return "geometry camera runs longer than the tiles";
    g.camera_of.insert(g.camera_of.end(), run, camera);
    kinds.insert(kinds.end(), run, kind);
  }
  if (g.camera_of.size() != pixels) return "geometry camera runs shorter than the tiles";

  g.depth.resize(pixels);
  const uint8_t* low = content.data();
  const uint8_t* high = content.data() + pixels;
  std::vector<uint16_t> codes, previous;
  size_t offset = 0;
  for (size_t k = 0; k < tiles.size(); ++k) {
    const uint32_t t = tiles[k];
    const int w = grid.tile_width(int(t)), h = grid.tile_height(int(t));
    const LeftTile left = left_tile_of(grid, tiles, k, previous);
    codes.assign(size_t(w) * size_t(h), 0);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        const size_t i = size_t(y * w + x), p2 = offset + i;
        const bool surface = g.camera_of[p2] != DeltaGeometry::kNoCamera && kinds[p2] == kSurface;
        const int32_t residual = unzigzag(uint16_t(low[p2] | high[p2] << 8));
        if (!surface && residual != 0) return "a geometry residual where no surface is";
        codes[i] = reconstructed(predicted(codes.data(), x, y, w, left), residual, surface);
        g.depth[p2] = g.camera_of[p2] == DeltaGeometry::kNoCamera ? 0.0f
                      : surface                                  ? depth_of_code(codes[i], scale)
                                                                 : std::numeric_limits<float>::infinity();
      }
    offset += codes.size();
    previous.swap(codes);
  }
  return std::nullopt;
}

}  // namespace frameless::net
