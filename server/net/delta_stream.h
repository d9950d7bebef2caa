#pragma once
// One client's side of the delta flow (proto/PROTOCOL.md, "ack"): which chunk versions it has
// been sent, how many deltas it has not acknowledged, and the cameras it sent, so each delta
// carries the latest pixels of every tile changed since the last delta sent, and echoes the
// client's own camera sequence and time for latency.
//
// Memory is bounded: a vector of chunk versions and a short list of cameras. A client that
// stops acknowledging simply gets no more deltas (at most kMaxUnackedDeltas in flight); what
// changes meanwhile coalesces, so the delta after it resumes carries everything.

#include <algorithm>
#include <cstdint>
#include <deque>
#include <map>
#include <tuple>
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

// The chunk versions (and cameras) of a View at one moment. A session takes one at most every
// few milliseconds and every client's delta is built against the newest, so clients that were
// sent the same snapshot before get the same delta now, built and encoded once.
struct ChunkSnapshot {
  uint64_t id = 0;  // 0: before any (every chunk at version 0)
  std::vector<uint64_t> versions;
  std::vector<uint32_t> cameras;         // the newest camera (session sequence) of each chunk's pixels
  std::vector<uint32_t> oldest_cameras;  // and the oldest
  void take(const engine::View& view, uint64_t new_id);
};

// Deltas built against the current snapshot, keyed by what they were built from, for the other
// clients of the session that need the same one. Cleared whenever a new snapshot is taken.
class SharedDeltas {
 public:
  struct Entry {
    std::vector<uint8_t> bytes;  // empty: nothing changed
    uint32_t newest_camera = 0;  // session sequences
    uint32_t oldest_camera = 0;
    DeltaStats stats;
  };
  struct Key {
    uint64_t baseline, snapshot;
    DeltaFormat format;
    bool operator<(const Key& o) const {
      return std::tie(baseline, snapshot, format.encoding, format.jpeg_quality, format.geometry) <
             std::tie(o.baseline, o.snapshot, o.format.encoding, o.format.jpeg_quality, o.format.geometry);
    }
  };
  const Entry* find(const Key& key) const {
    auto it = entries_.find(key);
    return it == entries_.end() ? nullptr : &it->second;
  }
  const Entry& put(const Key& key, Entry entry) { return entries_[key] = std::move(entry); }
  void clear() { entries_.clear(); }
  uint64_t reused = 0;  // deltas served from an entry another client's delta made

 private:
  std::map<Key, Entry> entries_;
};

class DeltaStream {
 public:
  DeltaStream() = default;

  // Starts over on (another) View: the next delta carries every tile rendered so far.
  void reset(const engine::View& view);

  // The next delta carries every tile again (the client's format changed).
  void resend_all() {
    std::fill(sent_versions_.begin(), sent_versions_.end(), 0);
    baseline_ = 0;
  }

  // A camera this client sent, with the session-wide sequence the View knows it by.
  void camera_sent(uint32_t session_sequence, uint32_t client_sequence, double client_time);

  bool can_send() const { return unacked() < kMaxUnackedDeltas; }
  uint32_t unacked() const { return last_sent_ - last_acked_; }
  uint32_t last_sent() const { return last_sent_; }

  // The next delta, or nothing when no tile changed or too many deltas are unacknowledged.
  // The delta from what this client was last sent to `snapshot`; cache and shared, when given,
  // are the session's (its clients' common tile pixels and deltas).
  std::optional<std::vector<uint8_t>> next(const engine::View& view, const ChunkSnapshot& snapshot,
                                           const DeltaFormat& format, double server_time_ms,
                                           DeltaStats* stats = nullptr, TileCache* cache = nullptr,
                                           SharedDeltas* shared = nullptr);
  // Takes a snapshot of its own and builds against it (a client with a View to itself, tests).
  std::optional<std::vector<uint8_t>> next(const engine::View& view, const DeltaFormat& format,
                                           double server_time_ms, DeltaStats* stats = nullptr);

  // False when seq was never sent (the client is confused: an error reply).
  bool ack(uint32_t seq);

 private:
  SharedDeltas::Entry build(const engine::View& view, const ChunkSnapshot& snapshot, const DeltaFormat& format,
                            TileCache* cache);

  // Each pixel's depth and camera for the tiles, from the View's point cache, and its colour
  // into rgb (the raw payload) where it has a sample: a warping client needs the two to match.
  DeltaGeometry read_geometry(const engine::View& view, const std::vector<uint32_t>& tiles,
                              std::vector<uint8_t>& rgb) const;

  // This client's newest camera at or before a session sequence: its own seq and time (0, 0:
  // none of its cameras is that old).
  std::pair<uint32_t, double> own_camera_at(uint32_t session_sequence) const;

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
  ChunkSnapshot own_snapshot_;
  SharedDeltas::Entry scratch_;  // the delta just built, when there is no session to share it
  uint64_t baseline_ = 0;  // the snapshot this client was last sent
  uint32_t last_sent_ = 0;
  uint32_t last_acked_ = 0;
};

}  // namespace frameless::net
