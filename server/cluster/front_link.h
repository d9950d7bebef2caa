#pragma once
// Rank 0's side of an MPI job: a thread that tells every other rank about the front's Views
// (made, removed, camera, settings, scene clock) and writes the pixels they render into the
// front's Views, where the sessions' delta streams find them as if local threads had rendered
// them. Nothing here waits for a rank: control messages go out as non-blocking sends, a
// bounded number in flight per rank, and a rank that falls behind gets the latest state when it
// catches up (its chunks just age on the clients' screens meanwhile).

#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "cluster/mpi_job.h"
#include "cluster/send_queue.h"
#include "cluster/ticket_window.h"
#include "cluster/wire.h"
#include "engine/engine.h"
#include "scene/scene_catalog.h"

namespace frameless::cluster {

struct LinkCounters {
  std::atomic<uint64_t> batches{0}, batch_bytes{0}, remote_pixels{0}, control_rounds{0}, dropped_batches{0};
};

class FrontLink {
 public:
  FrontLink(MpiJob& job, TicketWindow& window, engine::Engine& engine, const SceneCatalog& scenes);
  ~FrontLink();  // tells every rank to stop, then joins
  FrontLink(const FrontLink&) = delete;
  FrontLink& operator=(const FrontLink&) = delete;

  const LinkCounters& counters() const { return counters_; }
  // The link's figures in Prometheus text (/metrics); any thread.
  std::string metrics_text() const;

 private:
  struct Tracked {
    uint64_t id = 0;
    std::weak_ptr<engine::View> view;
    const engine::View* identity = nullptr;
    bool sync = false;
    uint32_t ticket_slot = 0;
    uint64_t told_frame = UINT64_MAX;  // sync: the last frame every rank was told of
  };
  // What a rank was last told of a View.
  struct Told {
    uint64_t camera_version = 0, settings_version = 0;
    float pinned = 0.0f;
  };
  struct Rank {
    std::unique_ptr<SendQueue> sends;
    std::map<uint64_t, Told> told;
  };

  void run();
  bool track_views();
  bool tell_ranks();
  bool receive_batches();
  bool tell_frames();
  void apply(const ChunkBatch& batch);
  void apply(const JobBatch& batch);
  void apply(const RemovedBatch& batch);
  std::shared_ptr<engine::View> find(uint64_t id) const;

  MpiJob& job_;
  TicketWindow& window_;
  engine::Engine& engine_;
  // Removed sync Views whose ticket slot waits for every rank to let go of its replica.
  std::map<uint64_t, uint32_t> releasing_slots_;
  std::map<uint64_t, int> removal_acks_;
  std::vector<std::pair<std::string, std::shared_ptr<const Scene>>> scenes_;
  std::vector<Tracked> views_;  // the link thread's
  std::vector<Rank> ranks_;     // index = rank (0 unused)
  uint64_t next_id_ = 1;
  std::vector<uint8_t> receive_buffer_;
  LinkCounters counters_;
  std::atomic<bool> quit_{false};
  std::thread thread_;
};

}  // namespace frameless::cluster
