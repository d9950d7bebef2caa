#pragma once
// Compact geometry: a delta's per-pixel depth and camera (proto/PROTOCOL.md, "Geometry") in
// about a tenth of a byte a pixel on rendered scenes instead of five.
//
// - Depth is coded as inverse depth relative to the delta's nearest depth s: code
//   q = 65535 s / depth in [1, 65535].
// - Codes are predicted from their neighbours in the tile, left + above - above-left (exact on
//   any plane: inverse depth is affine in screen position), and coded near-losslessly (as
//   JPEG-LS does): the residual in steps of 2 kDepthCodeNear + 1 against the prediction from
//   the codes the decoder will have, so each integer code is off the exact one by at most
//   kDepthCodeNear + 0.5, and a plane costs nothing past its tile's first codes. Residuals are zigzagged
//   and split into a low and a high byte plane.
// - Error: s/depth is off by at most (kDepthCodeNear + 0.5) / 65535. A warp's error from a depth
//   error is parallax, proportional to the change of 1/depth, so that is a uniform bound on it:
//   for a camera moved by t across the view since the pixel was traced, the warped position is
//   off by at most f t (kDepthCodeNear + 0.5) / (65535 s) pixels (f: the focal length in
//   pixels). At 1280 pixels across 60 degrees (f = 1109) and a move of a tenth of the nearest
//   depth that is 0.007 pixels.
// - Each pixel's camera index and kind (surface or background) are run-length coded (a tile is
//   mostly one camera and one kind).
// - Planes and runs are one zstd frame.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "net/delta.h"
#include "net/tiles.h"

namespace frameless::net {

inline constexpr uint16_t kMaxDepthCode = 65535;
inline constexpr int32_t kDepthCodeNear = 4;

// The code a finite depth (> 0) stands at, unrounded: 65535 s / depth in [1, 65535].
double exact_code(float depth, float scale);
// The depth a (reconstructed, integer) code stands for: +infinity for 0.
float depth_of_code(uint16_t code, float scale);

// The geometry section of a delta whose payload holds `tiles` of `grid` in turn.
std::vector<uint8_t> encode_geometry(const DeltaGeometry& g, const TileGrid& grid, const std::vector<uint32_t>& tiles);

// Decodes a geometry section into g (depth as decoded floats: +infinity for the background,
// 0 where the camera is kNoCamera), or says what is wrong with it.
std::optional<std::string> decode_geometry(const uint8_t* data, size_t size, const TileGrid& grid,
                                           const std::vector<uint32_t>& tiles, DeltaGeometry& g);

}  // namespace frameless::net
