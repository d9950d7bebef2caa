#include "cluster/send_queue.h"

#include <chrono>
#include <thread>

namespace frameless::cluster {

SendQueue::~SendQueue() {
  // A send its rank never received (it stopped first) is cancelled, so its bytes can go.
  for (Send& s : in_flight_) {
    int done = 0;
    MPI_Test(&s.request, &done, MPI_STATUS_IGNORE);
    if (done) continue;
    MPI_Cancel(&s.request);
    MPI_Wait(&s.request, MPI_STATUS_IGNORE);
  }
}

bool SendQueue::room() {
  for (auto it = in_flight_.begin(); it != in_flight_.end();) {
    int done = 0;
    MPI_Test(&it->request, &done, MPI_STATUS_IGNORE);
    it = done ? in_flight_.erase(it) : std::next(it);
  }
  return in_flight_.size() < max_in_flight_;
}

void SendQueue::post(std::vector<uint8_t> bytes) {
  Send& s = in_flight_.emplace_back();
  s.bytes = std::move(bytes);
  bytes_posted_ += s.bytes.size();
  MPI_Isend(s.bytes.data(), int(s.bytes.size()), MPI_BYTE, rank_, tag_, MPI_COMM_WORLD, &s.request);
}

bool SendQueue::drain(double seconds) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (!in_flight_.empty()) {
    room();
    if (in_flight_.empty()) break;
    if (std::chrono::steady_clock::now() > deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return true;
}

}  // namespace frameless::cluster
