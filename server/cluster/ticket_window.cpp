#include "cluster/ticket_window.h"

#include "util/check.h"

namespace frameless::cluster {

class TicketWindow::Tickets final : public engine::FrameTickets {
 public:
  Tickets(TicketWindow& window, uint32_t slot, bool owned) : window_(window), slot_(slot), owned_(owned) {}
  ~Tickets() override {
    if (owned_) window_.release(slot_);
  }
  uint64_t load() override { return op(0, MPI_NO_OP); }
  uint64_t fetch_add() override { return op(1, MPI_SUM); }
  void store(uint64_t value) override { op(value, MPI_REPLACE); }
  uint32_t slot() const { return slot_; }

 private:
  uint64_t op(uint64_t operand, MPI_Op how) {
    uint64_t before = 0;
    MPI_Fetch_and_op(&operand, &before, MPI_UINT64_T, 0, MPI_Aint(slot_), how, window_.window_);
    MPI_Win_flush(0, window_.window_);  // complete at rank 0 before the result is used
    return before;
  }
  TicketWindow& window_;
  uint32_t slot_;
  bool owned_;
};

TicketWindow::TicketWindow(MpiJob& job) : job_(job), slots_(kSlots) {
  const MPI_Aint bytes = job.front() ? MPI_Aint(kSlots * sizeof(uint64_t)) : 0;
  MPI_Win_allocate(bytes, sizeof(uint64_t), MPI_INFO_NULL, MPI_COMM_WORLD, &base_, &window_);
  if (job.front())
    for (uint32_t i = 0; i < kSlots; ++i) base_[i] = 0;
  MPI_Barrier(MPI_COMM_WORLD);  // zeroed before any rank's epoch begins
  MPI_Win_lock_all(MPI_MODE_NOCHECK, window_);
  for (uint32_t i = kSlots; i-- > 0;) free_.push_back(i);
}

TicketWindow::~TicketWindow() {
  MPI_Win_unlock_all(window_);
  MPI_Win_free(&window_);
}

std::shared_ptr<engine::FrameTickets> TicketWindow::tickets(uint32_t slot) {
  FRAMELESS_CHECK(slot < kSlots);
  return std::make_shared<Tickets>(*this, slot, false);
}

std::shared_ptr<engine::FrameTickets> TicketWindow::allocate() {
  FRAMELESS_CHECK(job_.front());
  std::lock_guard lock(mutex_);
  FRAMELESS_CHECK(!free_.empty());  // serve --mpi bounds the sessions well below kSlots
  const uint32_t slot = free_.back();
  free_.pop_back();
  slots_[slot] = Slot{true, false, false, 0};
  return std::make_shared<Tickets>(*this, slot, true);
}

uint32_t TicketWindow::slot_of(const engine::FrameTickets& tickets) {
  return static_cast<const Tickets&>(tickets).slot();
}

void TicketWindow::free_if_done(Slot& s, uint32_t slot) {
  if (s.used && s.released && (!s.announced || s.acks == job_.size() - 1)) {
    s = Slot{};
    free_.push_back(slot);
  }
}

void TicketWindow::announce(uint32_t slot) {
  std::lock_guard lock(mutex_);
  slots_[slot].announced = true;
}

void TicketWindow::acknowledged(uint32_t slot) {
  std::lock_guard lock(mutex_);
  ++slots_[slot].acks;
  free_if_done(slots_[slot], slot);
}

void TicketWindow::release(uint32_t slot) {
  std::lock_guard lock(mutex_);
  slots_[slot].released = true;
  free_if_done(slots_[slot], slot);
}

size_t TicketWindow::free_slots() const {
  std::lock_guard lock(mutex_);
  return free_.size();
}

}  // namespace frameless::cluster
