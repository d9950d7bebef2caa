#pragma once
// One client's side of the delta flow (proto/PROTOCOL.md, "ack"): which chunk versions it has
// been sent, how many deltas it has not acknowledged, and the cameras it sent, so each delta
// carries the latest pixels of every tile changed since the last delta sent, and echoes the
// client's own camera sequence and time for latency.
//
// Memory is bounded: a vector of chunk versions and a short list of cameras. A client that
// stops acknowledging simply gets no more deltas (at most kMaxUnackedDeltas in flight); what
// changes meanwhile coalesces, so the delta after it resumes carries everything.

#include <cstdint>
#include <deque>
#include <optional>
#include <vector>

#include "engine/view.h"
#include "net/delta.h"
#include "net/protocol.h"
#include "net/tiles.h"

namespace frameless::net {

// The RGB8 pixels of each tile as last read from a View, with the chunk version they were read
// at. The clients of one session share one, so a tile that changed is read and converted once,
// not once per client. Used when tiles and chunks coincide (the default layout) in frameless
// mode; sync frames are read afresh for each delta.
class TileCache {
 public:
  void reset(int tiles, int tile_size) {
    versions_.assign(size_t(tiles), UINT64_MAX);
    rgb_.assign(size_t(tiles) * size_t(tile_size) * size_t(tile_size) * 3, 0);
    tile_bytes_ = size_t(tile_size) * size_t(tile_size) * 3;
  }
  bool fresh(uint32_t tile, uint64_t version) const { return tile < versions_.size() && versions_[tile] == version; }
  uint8_t* slot(uint32_t tile) { return &rgb_[size_t(tile) * tile_bytes_]; }
  void mark(uint32_t tile, uint64_t version) { versions_[tile] = version; }
  bool sized_for(int tiles) const { return versions_.size() == size_t(tiles); }

 private:
  std::vector<uint64_t> versions_;
  std::vector<uint8_t> rgb_;
  size_t tile_bytes_ = 0;
};

struct DeltaStats {
  uint64_t tiles = 0;
  uint64_t pixels = 0;
  uint64_t coalesced_updates = 0;  // chunk updates merged into this delta beyond one per chunk
};

class DeltaStream {
 public:
  DeltaStream() = default;

  // Starts over on (another) View: the next delta carries every tile rendered so far.
  void reset(const engine::View& view);

  // A camera this client sent, with the session-wide sequence the View knows it by.
  void camera_sent(uint32_t session_sequence, uint32_t client_sequence, double client_time);

  bool can_send() const { return unacked() < kMaxUnackedDeltas; }
  uint32_t unacked() const { return last_sent_ - last_acked_; }
  uint32_t last_sent() const { return last_sent_; }

  // The next delta, or nothing when no tile changed or too many deltas are unacknowledged.
  // cache, when given, is shared with the other clients of the same View.
  std::optional<std::vector<uint8_t>> next(const engine::View& view, Encoding encoding, int jpeg_quality,
                                           double server_time_ms, DeltaStats* stats = nullptr,
                                           TileCache* cache = nullptr);

  // False when seq was never sent (the client is confused: an error reply).
  bool ack(uint32_t seq);

 private:
  struct SentCamera {
    uint32_t session_sequence;
    uint32_t client_sequence;
    double client_time;
  };
  static constexpr size_t kCamerasKept = 256;

  TileGrid grid_;
  std::vector<std::vector<uint32_t>> chunk_tiles_;
  std::vector<uint64_t> sent_versions_;
  std::vector<uint8_t> tile_changed_;  // scratch
  std::vector<int64_t> tile_chunk_;    // the one chunk a tile is, or -1 when chunks are not tiles
  std::deque<SentCamera> cameras_;
  uint32_t last_sent_ = 0;
  uint32_t last_acked_ = 0;
};

}  // namespace frameless::net
