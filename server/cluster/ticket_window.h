#pragma once
// Sync mode's frame tickets across an MPI job: one 64-bit counter per sync View (frame << 32 |
// next job) in an MPI window on rank 0, which every rank's render threads take jobs from with
// MPI_Fetch_and_op, inside one passive-target epoch opened at start-up (MPI_Win_lock_all): the
// paper's fetch-and-op over the network. Rank 0 hands the counters (slots) out to its Views and
// takes one back only when its View is gone and every other rank has let go of its replica, so
// no rank ever takes a ticket from another View's counter.

#include <mpi.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "cluster/mpi_job.h"
#include "engine/sync_scheduler.h"

namespace frameless::cluster {

class TicketWindow {
 public:
  static constexpr uint32_t kSlots = 4096;

  explicit TicketWindow(MpiJob& job);  // collective: every rank, once
  ~TicketWindow();                     // collective
  TicketWindow(const TicketWindow&) = delete;
  TicketWindow& operator=(const TicketWindow&) = delete;

  // A View's counter in slot `slot` (any rank).
  std::shared_ptr<engine::FrameTickets> tickets(uint32_t slot);

  // --- rank 0: handing slots out ---
  // A free slot's counter for a new View; the slot comes back once release() and, if the
  // ranks were told of it (announce), every rank's acknowledgement (acknowledged) have come.
  std::shared_ptr<engine::FrameTickets> allocate();
  static uint32_t slot_of(const engine::FrameTickets& tickets);
  void announce(uint32_t slot);
  void acknowledged(uint32_t slot);  // one rank let go
  size_t free_slots() const;

 private:
  class Tickets;
  struct Slot {
    bool used = false, released = false, announced = false;
    int acks = 0;
  };
  void release(uint32_t slot);
  void free_if_done(Slot& s, uint32_t slot);

  MpiJob& job_;
  MPI_Win window_ = MPI_WIN_NULL;
  uint64_t* base_ = nullptr;
  mutable std::mutex mutex_;
  std::vector<Slot> slots_;
  std::vector<uint32_t> free_;
};

}  // namespace frameless::cluster
