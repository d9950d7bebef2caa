#pragma once
// One process's place in an MPI job (`mpirun -n N frameless serve --mpi`): MPI initialised for
// calls from several threads, this rank and the job's size, and which render slots of every
// View this rank's threads render. Rank 0 is the front (HTTP, WebSocket, sessions, the display
// framebuffer); every rank renders.

#include <cstdint>
#include <vector>

#include "engine/engine.h"

namespace frameless::cluster {

inline constexpr int kTagControl = 1;  // front -> rank: control messages (wire.h)
inline constexpr int kTagBatch = 2;    // rank -> front: chunk and job batches

class MpiJob {
 public:
  // MPI_Init_thread asking for MPI_THREAD_MULTIPLE (sync mode's render threads take tickets
  // through MPI themselves); throws UserError when the library cannot give it.
  MpiJob();
  ~MpiJob();  // MPI_Finalize
  MpiJob(const MpiJob&) = delete;
  MpiJob& operator=(const MpiJob&) = delete;

  int rank() const { return rank_; }
  int size() const { return size_; }
  bool front() const { return rank_ == 0; }

  // Every rank gives its thread count (collective, once at start-up): each View is partitioned
  // over all of them, rank by rank; returns this rank's slots.
  engine::RenderSlots share_slots(int threads);
  // Every rank's first slot and count (after share_slots).
  const std::vector<int>& rank_threads() const { return rank_threads_; }

 private:
  int rank_ = 0, size_ = 1;
  std::vector<int> rank_threads_;
};

}  // namespace frameless::cluster
