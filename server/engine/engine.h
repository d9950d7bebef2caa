#pragma once
// The pool of render threads. It renders every View it holds, quantum by quantum in turn, so
// Views (the service's sessions) share the threads fairly; Views come and go while it runs.
// Network and display code never run on these threads, and these threads take no lock that
// a reader holds: the only lock is the View list's, taken when the list changes. A thread with
// nothing to render in any View (each has converged) sleeps until a View's controls change.

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <thread>
#include <vector>

#include "engine/view.h"
#include "engine/work_signal.h"

namespace frameless::engine {

// Which of a View's render slots this Engine's threads render. One process renders every slot
// (first 0, total = its threads); the ranks of an MPI job (cluster/) share one static partition
// of each View over all their threads, each Engine rendering its own run of slots.
struct RenderSlots {
  int first = 0;
  int total = 0;  // 0: the Engine's thread count
};

class Engine {
 public:
  explicit Engine(int threads, RenderSlots slots = {});
  ~Engine();  // stops and joins every thread
  Engine(const Engine&) = delete;
  Engine& operator=(const Engine&) = delete;

  int threads() const { return int(threads_.size()); }
  // The slots every View is partitioned into, and the first this Engine's thread 0 renders.
  int total_slots() const { return total_slots_; }
  int first_slot() const { return first_slot_; }
  // Threads asleep because every View they render has converged (metrics, tests).
  int resting_threads() const { return resting_threads_.load(std::memory_order_acquire); }

  // Where sync Views made from now on take their frame tickets (an MPI job's window), unless
  // their config names some; unset: each View its own counter. Set before any View is made.
  void set_sync_tickets(std::function<std::shared_ptr<FrameTickets>()> make) { make_tickets_ = std::move(make); }

  // Makes a View for this engine's threads and starts rendering it.
  std::shared_ptr<View> create_view(std::shared_ptr<const Scene> scene, const ViewConfig& config);
  // Stops rendering the View; returns once no thread renders it any more.
  void remove_view(const std::shared_ptr<View>& view);
  size_t view_count() const;
  // The Views rendered now (a copy of the list).
  std::vector<std::shared_ptr<View>> views() const;

  // Parks every thread between quanta and returns when all are parked: Views are then in a
  // known state (their pixel state may be read). resume() starts them again.
  void pause();
  void resume();

  // Pixels a thread renders of one View before turning to the next.
  static constexpr uint32_t kQuantumPixels = 4096;

 private:
  void run(int index);
  void park(int index, std::unique_lock<std::mutex>& lock);

  int first_slot_ = 0, total_slots_ = 0;
  std::function<std::shared_ptr<FrameTickets>()> make_tickets_;
  WorkSignal work_;
  std::atomic<int> resting_threads_{0};
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::condition_variable parked_changed_;
  std::vector<std::shared_ptr<View>> views_;
  std::atomic<uint64_t> generation_{0};
  std::atomic<bool> quit_{false};
  std::atomic<bool> pause_requested_{false};
  int parked_ = 0;
  // Per thread: the generation of the list it renders, so remove_view can wait for it to let go.
  std::unique_ptr<std::atomic<uint64_t>[]> seen_generation_;
  std::vector<std::thread> threads_;
};

}  // namespace frameless::engine
