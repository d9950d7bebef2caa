#pragma once
// A rank other than the front: it holds a replica of each of the front's Views (the same scene,
// configuration and partition), renders its own slots of them with its Engine, and sends each
// chunk that changed back to the front: every pixel's display word and last sample, in batches,
// a bounded number in flight. Controls come from the front as they change; no rank waits for
// another. Server-side reprojection is the front's (it holds every rank's samples), so replicas
// never warp.

#include <atomic>
#include <cstdint>
#include <deque>
#include <map>
#include <mutex>
#include <memory>
#include <vector>

#include "cluster/mpi_job.h"
#include "cluster/send_queue.h"
#include "cluster/ticket_window.h"
#include "cluster/wire.h"
#include "engine/engine.h"
#include "scene/scene_catalog.h"

namespace frameless::cluster {

class ReplicaLink {
 public:
  ReplicaLink(MpiJob& job, TicketWindow& window, engine::Engine& engine, const SceneCatalog& scenes);
  ~ReplicaLink();
  // Runs until the front says stop, or stop_requested becomes true (a signal).
  void run(const std::atomic<bool>& stop_requested);

 private:
  struct Replica {
    std::shared_ptr<engine::View> view;
    std::vector<uint32_t> chunks;          // the chunks this rank's slots own
    std::vector<uint64_t> sent_version;    // parallel: the chunk version last sent
    size_t next = 0;                       // where the next batch starts looking (round robin)
    // This rank's camera versions (low 32 bits) and the front's they stand for, newest last.
    std::vector<std::pair<uint32_t, uint32_t>> versions;
    engine::ViewStats reported;            // the work already reported
  };

  bool receive_control();
  void apply(const ControlMessage& m);
  bool send_chunks();
  bool send_jobs();
  uint32_t front_version(const Replica& r, uint32_t local) const;
  void remember_camera(Replica& r, uint64_t front_version);

  MpiJob& job_;
  TicketWindow& window_;
  engine::Engine& engine_;
  const SceneCatalog& scenes_;
  std::map<uint64_t, Replica> replicas_;
  SendQueue sends_;
  std::vector<char> receive_buffer_;
  bool stopped_ = false;
  // Sync jobs the render threads finished, in order; every one must reach the front.
  std::mutex outbox_mutex_;
  std::deque<JobBatch> outbox_;
};

}  // namespace frameless::cluster
