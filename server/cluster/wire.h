#pragma once
// What the ranks of an MPI job (`serve --mpi`) say to each other. Rank 0, the front, owns the
// sessions; the other ranks hold a replica of each View and render their share of it.
// - front -> rank: control messages, JSON text: a View made or removed, its camera (with the
//   front's camera version, so samples can be put in the front's numbering), settings, scene
//   clock, a sync frame to render, stop.
// - rank -> front: binary batches: frameless chunks (each pixel's display word and last sample)
//   or a sync job's pixels, with the work done since the last batch.
// Every decoder checks every length and index and throws WireError; a rank is trusted code,
// but a corrupt message must never write outside a View.

#include <cstdint>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <vector>

#include "engine/view.h"

namespace frameless::cluster {

struct WireError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class ControlOp { view, remove, camera, settings, clock, frame, stop };

struct ControlMessage {
  ControlOp op = ControlOp::stop;
  uint64_t view = 0;  // the front's id of the View
  // view: the View to make
  uint32_t scene_index = 0;  // in the catalog every rank loaded from the same arguments
  std::string scene_name;
  engine::ViewConfig config;  // mode, size, chunk size, seed, rest, settings, camera, clock_start
  // view, camera, frame: the front's camera version of config.camera
  uint64_t camera_version = 0;
  // view, clock: the pinned scene time, or none while the clock runs
  std::optional<float> pinned_time;
  // view (sync): the View's ticket counter in the job's window (ticket_window.h)
  uint32_t ticket_slot = 0;
  // frame (sync): the frame number and the scene time it shows
  uint64_t frame = 0;
  float frame_time = 0.0f;
};

std::string encode_control(const ControlMessage& message);
ControlMessage decode_control(std::string_view text);

// One frameless chunk as a rank sends it: the chunk's pixels in curve order (ChunkLayout).
struct WirePixel {
  uint32_t display = 0;  // RGBA8 as shown
  float point[3] = {};   // the last sample's world point, or direction for the background
  uint32_t kind = 0;     // engine::PointCache kind
  uint32_t sample = 0;   // the last sample's RGBA8
  uint32_t camera = 0;   // its camera version, in the front's numbering (low 32 bits)
};
static_assert(sizeof(WirePixel) == 28);

struct WireWork {
  uint64_t pixels = 0, primary = 0, shadow = 0, secondary = 0;
};

struct ChunkBatch {
  uint64_t view = 0;
  WireWork work;
  struct Chunk {
    uint32_t index = 0;
    uint32_t oldest_camera = 0, newest_camera = 0;  // camera sequences, as Framebuffer keeps them
    std::vector<WirePixel> pixels;
  };
  std::vector<Chunk> chunks;
};

// A sync job a rank rendered: its tiles' pixels, tile after tile, row by row within a tile.
struct JobBatch {
  uint64_t view = 0;
  WireWork work;
  uint64_t frame = 0;
  uint32_t job = 0;
  std::vector<uint32_t> pixels;
};

// A replica is gone: its View's resources (a ticket slot) may be given to another.
struct RemovedBatch {
  uint64_t view = 0;
};

enum class BatchKind { chunks, job, removed };
std::vector<uint8_t> encode_batch(const ChunkBatch& batch);
std::vector<uint8_t> encode_batch(const JobBatch& batch);
std::vector<uint8_t> encode_batch(const RemovedBatch& batch);
// Which batch the bytes hold (WireError when neither).
BatchKind batch_kind(std::span<const uint8_t> bytes);
ChunkBatch decode_chunk_batch(std::span<const uint8_t> bytes);
JobBatch decode_job_batch(std::span<const uint8_t> bytes);
RemovedBatch decode_removed_batch(std::span<const uint8_t> bytes);

// Bytes a chunk of n pixels adds to a batch.
size_t chunk_wire_bytes(size_t pixels);

}  // namespace frameless::cluster
