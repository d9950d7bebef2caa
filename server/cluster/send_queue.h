#pragma once
// Non-blocking sends to one rank, bounded in flight: a message is posted with MPI_Isend and its
// bytes kept until MPI says the send completed. The links never block on a slow rank: when
// the bound is reached they stop handing it messages, and what they would have sent ages
// where it is (the latest pixels or camera are read again when room comes back).

#include <mpi.h>

#include <cstdint>
#include <list>
#include <string>
#include <vector>

namespace frameless::cluster {

class SendQueue {
 public:
  SendQueue(int rank, int tag, size_t max_in_flight) : rank_(rank), tag_(tag), max_in_flight_(max_in_flight) {}
  ~SendQueue();  // cancels what is still in flight
  SendQueue(const SendQueue&) = delete;
  SendQueue& operator=(const SendQueue&) = delete;

  // Retires completed sends; true when another message may be posted.
  bool room();
  void post(std::vector<uint8_t> bytes);
  void post(const std::string& text) { post(std::vector<uint8_t>(text.begin(), text.end())); }
  size_t in_flight() const { return in_flight_.size(); }
  uint64_t bytes_posted() const { return bytes_posted_; }
  // Waits up to `seconds` for every send to complete; false if some did not.
  bool drain(double seconds);

 private:
  struct Send {
    MPI_Request request = MPI_REQUEST_NULL;
    std::vector<uint8_t> bytes;
  };
  int rank_, tag_;
  size_t max_in_flight_;
  std::list<Send> in_flight_;
  uint64_t bytes_posted_ = 0;
};

}  // namespace frameless::cluster
