#include "engine/engine.h"

#include <pthread.h>

#include <algorithm>
#include <string>

#include "util/check.h"

namespace frameless::engine {

Engine::Engine(int threads, RenderSlots slots)
    : first_slot_(slots.first), total_slots_(slots.total ? slots.total : threads) {
  FRAMELESS_CHECK(threads > 0);
  FRAMELESS_CHECK(first_slot_ >= 0 && first_slot_ + threads <= total_slots_);
  seen_generation_ = std::make_unique<std::atomic<uint64_t>[]>(size_t(threads));
  for (int i = 0; i < threads; ++i) threads_.emplace_back([this, i] { run(i); });
}

Engine::~Engine() {
  {
    std::lock_guard lock(mutex_);
    quit_.store(true);
  }
  wake_.notify_all();
  work_.notify();
  for (std::thread& t : threads_) t.join();
}

std::shared_ptr<View> Engine::create_view(std::shared_ptr<const Scene> scene, const ViewConfig& config) {
  ViewConfig c = config;
  if (c.mode == Mode::sync && !c.sync_cluster.tickets && make_tickets_) c.sync_cluster.tickets = make_tickets_();
  auto view = std::make_shared<View>(std::move(scene), c, total_slots_, first_slot_, threads());
  view->set_signal(&work_);
  {
    std::lock_guard lock(mutex_);
    views_.push_back(view);
    generation_.fetch_add(1, std::memory_order_release);
  }
  wake_.notify_all();
  work_.notify();
  return view;
}

void Engine::remove_view(const std::shared_ptr<View>& view) {
  uint64_t generation;
  {
    std::lock_guard lock(mutex_);
    views_.erase(std::remove(views_.begin(), views_.end(), view), views_.end());
    view->set_signal(nullptr);  // the View may outlive this Engine
    generation = generation_.fetch_add(1, std::memory_order_release) + 1;
  }
  wake_.notify_all();
  work_.notify();
  // Each thread takes the new list at its next quantum, or is parked and holds none.
  std::unique_lock lock(mutex_);
  parked_changed_.wait(lock, [&] {
    for (size_t i = 0; i < threads_.size(); ++i)
      if (seen_generation_[i].load(std::memory_order_acquire) < generation) return false;
    return true;
  });
}

size_t Engine::view_count() const {
  std::lock_guard lock(mutex_);
  return views_.size();
}

std::vector<std::shared_ptr<View>> Engine::views() const {
  std::lock_guard lock(mutex_);
  return views_;
}

void Engine::pause() {
  std::unique_lock lock(mutex_);
  pause_requested_.store(true);
  work_.notify();  // resting threads park too
  parked_changed_.wait(lock, [&] { return parked_ == threads(); });
}

void Engine::resume() {
  {
    std::lock_guard lock(mutex_);
    pause_requested_.store(false);
  }
  wake_.notify_all();
  work_.notify();
}

void Engine::park(int index, std::unique_lock<std::mutex>& lock) {
  seen_generation_[size_t(index)].store(UINT64_MAX, std::memory_order_release);  // holds no View
  ++parked_;
  parked_changed_.notify_all();
  wake_.wait(lock, [&] { return quit_.load() || (!pause_requested_.load() && !views_.empty()); });
  --parked_;
}

void Engine::run(int index) {
  // Named for top -H and perf: which thread renders and which serves.
  pthread_setname_np(pthread_self(), ("render-" + std::to_string(first_slot_ + index)).substr(0, 15).c_str());
  std::vector<std::shared_ptr<View>> views;
  uint64_t seen = UINT64_MAX;
  while (!quit_.load(std::memory_order_relaxed)) {
    if (pause_requested_.load(std::memory_order_relaxed) || seen != generation_.load(std::memory_order_acquire)) {
      std::unique_lock lock(mutex_);
      views.clear();
      if (pause_requested_.load() || views_.empty()) {
        park(index, lock);
        if (quit_.load()) break;
      }
      views = views_;
      seen = generation_.load();
      seen_generation_[size_t(index)].store(seen, std::memory_order_release);
      parked_changed_.notify_all();
      continue;
    }
    const uint64_t epoch = work_.epoch();  // before looking, so no change made meanwhile is missed
    bool worked = false;
    const int slot = first_slot_ + index;
    for (const std::shared_ptr<View>& view : views) worked |= view->render_quantum(slot, kQuantumPixels) > 0;
    if (worked) continue;
    bool resting = true;
    for (const std::shared_ptr<View>& view : views) resting &= view->resting(slot);
    // A pause, quit or new View list announced before the epoch was read is seen here; one
    // announced after it moves the epoch, so the wait returns at once.
    if (pause_requested_.load() || quit_.load() || seen != generation_.load(std::memory_order_acquire)) continue;
    if (resting) {
      // Every View has converged: sleep until a camera, a setting or the View list changes.
      resting_threads_.fetch_add(1, std::memory_order_acq_rel);
      work_.wait(epoch);
      resting_threads_.fetch_sub(1, std::memory_order_acq_rel);
    } else {
      std::this_thread::yield();  // a sync View waits on another thread's last job: let it run
    }
  }
  std::lock_guard lock(mutex_);
  seen_generation_[size_t(index)].store(UINT64_MAX, std::memory_order_release);
  parked_changed_.notify_all();
}

}  // namespace frameless::engine
