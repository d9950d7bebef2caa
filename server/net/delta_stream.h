#pragma once
// One client's side of the delta flow (proto/PROTOCOL.md, "ack"): which chunk versions it has
// been sent, how many deltas it has not acknowledged, and the cameras it sent, so each delta
// carries the latest pixels of every tile changed since the last delta sent, and echoes the
// client's own camera sequence and time for latency.
//
// A delta may be given a byte budget (DeliveryPolicy: what the client's link carries in a few
// tens of milliseconds): it then holds the chunks that changed most since this client got them
// last (a signature of 4x4 samples per tile against the one sent; each delta a chunk waits adds
// to its claim, so none starves), and the rest follow in the next deltas.
//
// Memory is bounded: a vector of chunk versions, 48 bytes of signature a tile and a short list
// of cameras. A client that stops acknowledging simply gets no more deltas (at most
// kMaxUnackedDeltas in flight); what changes meanwhile coalesces, so the delta after it resumes
// carries everything.

#include <algorithm>
#include <array>
#include <limits>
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
  uint64_t chunks_sent = 0;        // changed chunks this delta carries
  uint64_t chunks_left = 0;        // changed chunks the budget left for the next deltas
  Encoding encoding = Encoding::raw;  // what this delta was encoded with
  int jpeg_quality = 0;               // and at what quality, for jpeg (else 0)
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
    std::fill(lossy_.begin(), lossy_.end(), 0);
    lossy_chunks_ = 0;
    baseline_ = 0;
  }
  // Chunks this client has only as a lossy stand-in (over_budget's JPEG), to send again exact.
  size_t lossy_chunks() const { return lossy_chunks_; }

  // A camera this client sent, with the session-wide sequence the View knows it by.
  void camera_sent(uint32_t session_sequence, uint32_t client_sequence, double client_time);

  bool can_send() const { return unacked() < kMaxUnackedDeltas; }
  uint32_t unacked() const { return last_sent_ - last_acked_; }
  uint32_t last_sent() const { return last_sent_; }

  // The next delta, or nothing when no tile changed or too many deltas are unacknowledged.
  // The delta from what this client was last sent to `snapshot`; cache and shared, when given,
  // are the session's (its clients' common tile pixels and deltas). In frameless mode a delta
  // whose estimated size is over budget_bytes holds the most changed chunks that fit (at least
  // one); sync frames always go whole (a part of one would tear).
  std::optional<std::vector<uint8_t>> next(const engine::View& view, const ChunkSnapshot& snapshot,
                                           const DeltaFormat& format, double server_time_ms,
                                           DeltaStats* stats = nullptr, TileCache* cache = nullptr,
                                           SharedDeltas* shared = nullptr,
                                           size_t budget_bytes = std::numeric_limits<size_t>::max(),
                                           const DeltaFormat* over_budget = nullptr);
  // Takes a snapshot of its own and builds against it (a client with a View to itself, tests).
  std::optional<std::vector<uint8_t>> next(const engine::View& view, const DeltaFormat& format,
                                           double server_time_ms, DeltaStats* stats = nullptr,
                                           size_t budget_bytes = std::numeric_limits<size_t>::max());

  // False when seq was never sent (the client is confused: an error reply).
  bool ack(uint32_t seq);

 private:
  SharedDeltas::Entry build(const engine::View& view, const ChunkSnapshot& snapshot, const DeltaFormat& format,
                            TileCache* cache, const std::vector<uint32_t>& chunks);

  // Keeps the changed chunks that matter most and fit the budget (ascending again).
  void choose_within(const engine::View& view, size_t budget_bytes, const DeltaFormat& format);
  // The 4x4-sample signature of a tile as the framebuffer holds it now.
  using Signature = std::array<uint8_t, 48>;
  Signature signature_of(const engine::View& view, uint32_t tile) const;
  // Estimated encoded bytes a pixel, learned from this client's deltas (or a first guess), and
  // of the chunks in changed_.
  double& bytes_per_pixel(const DeltaFormat& format);
  double estimated_bytes_per_pixel(const DeltaFormat& format);
  double estimated_bytes(const DeltaFormat& format);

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
  std::vector<uint32_t> changed_;      // scratch: the chunks of the delta being made
  std::vector<uint64_t> chunk_pixels_;
  std::vector<uint32_t> chunk_sent_at_;  // the delta sequence that last carried each chunk
  std::vector<Signature> sent_signature_;  // per tile, as last sent
  // By encoding (JPEG: by quality, [1, 100]), without/with geometry; 0: none yet.
  double bytes_per_pixel_[kEncodingCount][2] = {};
  double jpeg_bytes_per_pixel_[101][2] = {};
  bool partial_ = false;  // a budget left changes unsent: sent_versions_ is no snapshot's
  std::vector<uint8_t> lossy_;  // per chunk: what this client has of it was sent lossy
  size_t lossy_chunks_ = 0;
  std::vector<int64_t> tile_chunk_;    // the one chunk a tile is, or -1 when chunks are not tiles
  std::deque<SentCamera> cameras_;
  ChunkSnapshot own_snapshot_;
  SharedDeltas::Entry scratch_;  // the delta just built, when there is no session to share it
  uint64_t baseline_ = 0;  // the snapshot this client was last sent
  uint32_t last_sent_ = 0;
  uint32_t last_acked_ = 0;
};

}  // namespace frameless::net
