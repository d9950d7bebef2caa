#include "net/delta.h"

#include <turbojpeg.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <fmt/format.h>
#include <memory>

#include "net/geometry_codec.h"
#include "net/wire_bytes.h"
#include "util/check.h"
#include "util/zstd_contexts.h"

namespace frameless::net {
namespace {

struct JpegCompressor {
  tjhandle handle = tjInitCompress();
  ~JpegCompressor() { tjDestroy(handle); }
};
struct JpegDecompressor {
  tjhandle handle = tjInitDecompress();
  ~JpegDecompressor() { tjDestroy(handle); }
};

int atlas_columns(size_t tiles) { return std::max(1, int(std::ceil(std::sqrt(double(tiles))))); }

}  // namespace

const char* to_string(Encoding e) { return size_t(e) < kEncodingCount ? kEncodingNames[size_t(e)] : "?"; }

std::optional<Encoding> encoding_from_string(const std::string& name) {
  for (Encoding e : kEncodings)
    if (name == to_string(e)) return e;
  return std::nullopt;
}

std::vector<std::string> encoding_names() { return {std::begin(kEncodingNames), std::end(kEncodingNames)}; }

size_t raw_payload_bytes(const TileGrid& grid, const std::vector<uint32_t>& tiles) {
  size_t bytes = 0;
  for (uint32_t t : tiles) bytes += size_t(grid.tile_width(int(t))) * size_t(grid.tile_height(int(t))) * 3;
  return bytes;
}

std::vector<uint8_t> encode_delta(const Delta& d, int jpeg_quality) {
  const TileGrid grid(int(d.width), int(d.height), d.tile_size);
  FRAMELESS_CHECK(d.rgb.size() == raw_payload_bytes(grid, d.tiles));
  std::vector<uint8_t> out;
  out.reserve(kDeltaHeaderBytes + 4 * d.tiles.size() + (d.encoding == Encoding::raw ? d.rgb.size() : d.rgb.size() / 4));
  for (char c : {'F', 'L', 'D', '2'}) out.push_back(uint8_t(c));
  put_le<uint8_t>(out, uint8_t(d.encoding));
  put_le<uint8_t>(out, d.geometry ? kDeltaHasGeometry : 0);
  put_le<uint16_t>(out, d.tile_size);
  put_le<uint32_t>(out, d.sequence);
  put_le<uint32_t>(out, d.camera_sequence);
  put_le<double>(out, d.camera_client_time);
  put_le<double>(out, d.server_time_ms);
  put_le<uint32_t>(out, d.oldest_camera_sequence);
  std::vector<uint8_t> geometry;
  if (d.geometry) {
    FRAMELESS_CHECK(d.geometry->depth.size() == d.rgb.size() / 3);
    geometry = encode_geometry(*d.geometry, grid, d.tiles);
  }
  put_le<uint32_t>(out, uint32_t(geometry.size()));
  put_le<double>(out, d.oldest_camera_client_time);
  put_le<uint32_t>(out, d.width);
  put_le<uint32_t>(out, d.height);
  put_le<uint32_t>(out, uint32_t(d.tiles.size()));
  for (uint32_t t : d.tiles) put_le<uint32_t>(out, t);
  out.insert(out.end(), geometry.begin(), geometry.end());

  switch (d.encoding) {
    case Encoding::raw:
      out.insert(out.end(), d.rgb.begin(), d.rgb.end());
      break;
    case Encoding::zstd: {
      size_t base = out.size();
      out.resize(base + ZSTD_compressBound(d.rgb.size()));
      // Level 1: the fastest setting still saves most of the bytes on rendered images.
      size_t n = ZSTD_compressCCtx(ZstdCompressor::of_this_thread(), out.data() + base, out.size() - base,
                                   d.rgb.data(), d.rgb.size(), 1);
      FRAMELESS_CHECK(!ZSTD_isError(n));
      out.resize(base + n);
      break;
    }
    case Encoding::jpeg: {
      if (d.tiles.empty()) break;
      const int ts = d.tile_size, cols = atlas_columns(d.tiles.size());
      const int rows = int((d.tiles.size() + size_t(cols) - 1) / size_t(cols));
      const int aw = cols * ts, ah = rows * ts;
      std::vector<uint8_t> atlas(size_t(aw) * size_t(ah) * 3, 0);
      size_t offset = 0;
      for (size_t k = 0; k < d.tiles.size(); ++k) {
        int tw = grid.tile_width(int(d.tiles[k])), th = grid.tile_height(int(d.tiles[k]));
        int ax = int(k % size_t(cols)) * ts, ay = int(k / size_t(cols)) * ts;
        for (int y = 0; y < th; ++y) {
          std::memcpy(&atlas[(size_t(ay + y) * size_t(aw) + size_t(ax)) * 3], &d.rgb[offset], size_t(tw) * 3);
          offset += size_t(tw) * 3;
        }
      }
      thread_local JpegCompressor compressor;
      unsigned char* jpeg = nullptr;
      unsigned long jpeg_size = 0;
      int rc = tjCompress2(compressor.handle, atlas.data(), aw, aw * 3, ah, TJPF_RGB, &jpeg, &jpeg_size, TJSAMP_420,
                           std::clamp(jpeg_quality, 1, 100), TJFLAG_FASTDCT);
      FRAMELESS_CHECK(rc == 0);
      out.insert(out.end(), jpeg, jpeg + jpeg_size);
      tjFree(jpeg);
      break;
    }
  }
  return out;
}

DecodeResult decode_delta(const uint8_t* data, size_t size) {
  auto fail = [](std::string why) { return DecodeResult{std::nullopt, std::move(why)}; };
  if (size < kDeltaHeaderBytes) return fail("shorter than the header");
  if (std::memcmp(data, "FLD2", 4) != 0) return fail("bad magic");
  Delta d;
  uint8_t encoding = data[4];
  if (encoding >= kEncodingCount) return fail(fmt::format("unknown encoding {}", encoding));
  d.encoding = Encoding(encoding);
  const uint8_t flags = data[5];
  if (flags & ~kDeltaHasGeometry) return fail(fmt::format("unknown flags {:#x}", flags));
  const uint32_t geometry_bytes = get_le<uint32_t>(data + 36);
  if (!(flags & kDeltaHasGeometry) && geometry_bytes != 0) return fail("geometry length without the geometry flag");
  d.tile_size = get_le<uint16_t>(data + 6);
  d.sequence = get_le<uint32_t>(data + 8);
  d.camera_sequence = get_le<uint32_t>(data + 12);
  d.camera_client_time = get_le<double>(data + 16);
  d.server_time_ms = get_le<double>(data + 24);
  d.oldest_camera_sequence = get_le<uint32_t>(data + 32);
  d.oldest_camera_client_time = get_le<double>(data + 40);
  d.width = get_le<uint32_t>(data + 48);
  d.height = get_le<uint32_t>(data + 52);
  uint32_t n = get_le<uint32_t>(data + 56);
  if (d.tile_size == 0 || d.width == 0 || d.height == 0 || d.width > 65536 || d.height > 65536)
    return fail("bad image or tile size");
  // Bounds before anything is sized from the header: the tile count must fit the grid's int,
  // and no payload may decode to more than kMaxDecodedBytes (a zstd frame or a JPEG header can
  // claim any size in a few bytes).
  const uint64_t tiles_x = (d.width + d.tile_size - 1) / d.tile_size, tiles_y = (d.height + d.tile_size - 1) / d.tile_size;
  if (tiles_x * tiles_y > (uint64_t(1) << 24)) return fail("too many tiles");
  const TileGrid grid(int(d.width), int(d.height), d.tile_size);
  if (n > uint32_t(grid.count()) || size < kDeltaHeaderBytes + 4 * size_t(n)) return fail("bad tile count");
  for (uint32_t i = 0; i < n; ++i) {
    uint32_t t = get_le<uint32_t>(data + kDeltaHeaderBytes + 4 * i);
    if (t >= uint32_t(grid.count()) || (i > 0 && t <= d.tiles.back())) return fail("tile indices not ascending in range");
    d.tiles.push_back(t);
  }
  const uint8_t* section = data + kDeltaHeaderBytes + 4 * size_t(n);
  const size_t after_tiles = size - (kDeltaHeaderBytes + 4 * size_t(n));
  const size_t raw = raw_payload_bytes(grid, d.tiles);
  if (raw > kMaxDecodedBytes) return fail("the tiles' pixels exceed the decoder's limit");
  if (geometry_bytes > after_tiles) return fail("geometry longer than the message");
  if (flags & kDeltaHasGeometry) {
    DeltaGeometry g;
    if (auto problem = decode_geometry(section, geometry_bytes, grid, d.tiles, g)) return fail(*problem);
    d.geometry = std::move(g);
  }
  const uint8_t* payload = section + geometry_bytes;
  const size_t payload_size = after_tiles - geometry_bytes;
  switch (d.encoding) {
    case Encoding::raw:
      if (payload_size != raw) return fail("raw payload size mismatch");
      d.rgb.assign(payload, payload + payload_size);
      break;
    case Encoding::zstd: {
      unsigned long long content = ZSTD_getFrameContentSize(payload, payload_size);
      if (content != raw) return fail("zstd content size mismatch");
      d.rgb.resize(raw);
      size_t got = ZSTD_decompressDCtx(ZstdDecompressor::of_this_thread(), d.rgb.data(), raw, payload, payload_size);
      if (ZSTD_isError(got) || got != raw) return fail("zstd frame does not decompress");
      break;
    }
    case Encoding::jpeg: {
      if (n == 0) break;
      thread_local JpegDecompressor decompressor;
      int w = 0, h = 0, subsampling = 0, colorspace = 0;
      if (tjDecompressHeader3(decompressor.handle, payload, (unsigned long)payload_size, &w, &h, &subsampling,
                              &colorspace) != 0)
        return fail("not a JPEG");
      const int ts = d.tile_size, cols = atlas_columns(n);
      if (w != cols * ts || h != int((n + uint32_t(cols) - 1) / uint32_t(cols)) * ts) return fail("atlas size mismatch");
      if (size_t(w) * size_t(h) * 3 > kMaxDecodedBytes) return fail("the atlas exceeds the decoder's limit");
      std::vector<uint8_t> atlas(size_t(w) * size_t(h) * 3);
      if (tjDecompress2(decompressor.handle, payload, (unsigned long)payload_size, atlas.data(), w, w * 3, h, TJPF_RGB,
                        0) != 0)
        return fail("JPEG does not decode");
      for (size_t k = 0; k < n; ++k) {
        int tw = grid.tile_width(int(d.tiles[k])), th = grid.tile_height(int(d.tiles[k]));
        int ax = int(k % size_t(cols)) * ts, ay = int(k / size_t(cols)) * ts;
        for (int y = 0; y < th; ++y) {
          const uint8_t* row = &atlas[(size_t(ay + y) * size_t(w) + size_t(ax)) * 3];
          d.rgb.insert(d.rgb.end(), row, row + size_t(tw) * 3);
        }
      }
      break;
    }
  }
  return {std::move(d), ""};
}

}  // namespace frameless::net
