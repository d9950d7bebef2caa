#include "cluster/mpi_job.h"

#include <mpi.h>

#include <fmt/format.h>

#include "util/user_error.h"

namespace frameless::cluster {

MpiJob::MpiJob() {
  int provided = 0;
  MPI_Init_thread(nullptr, nullptr, MPI_THREAD_MULTIPLE, &provided);
  if (provided < MPI_THREAD_MULTIPLE) {
    MPI_Finalize();
    throw UserError("--mpi: this MPI library cannot be called from several threads (MPI_THREAD_MULTIPLE)");
  }
  MPI_Comm_rank(MPI_COMM_WORLD, &rank_);
  MPI_Comm_size(MPI_COMM_WORLD, &size_);
}

MpiJob::~MpiJob() { MPI_Finalize(); }

engine::RenderSlots MpiJob::share_slots(int threads) {
  rank_threads_.assign(size_t(size_), 0);
  MPI_Allgather(&threads, 1, MPI_INT, rank_threads_.data(), 1, MPI_INT, MPI_COMM_WORLD);
  engine::RenderSlots slots;
  for (int r = 0; r < size_; ++r) {
    if (r == rank_) slots.first = slots.total;
    slots.total += rank_threads_[size_t(r)];
  }
  return slots;
}

}  // namespace frameless::cluster
