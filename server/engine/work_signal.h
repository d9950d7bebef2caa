#pragma once
// How a resting render thread learns that there is work again: whoever changes what a View
// shows (a camera, a setting, a View added) calls notify(); a thread with nothing to render
// waits for the epoch to move past the one it saw before it looked for work, so a change made
// while it was looking is never missed.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <mutex>

namespace frameless::engine {

class WorkSignal {
 public:
  uint64_t epoch() const { return epoch_.load(std::memory_order_acquire); }
  void notify() {
    {
      std::lock_guard lock(mutex_);
      epoch_.fetch_add(1, std::memory_order_release);
    }
    changed_.notify_all();
  }
  // Returns once the epoch differs from seen.
  void wait(uint64_t seen) {
    std::unique_lock lock(mutex_);
    changed_.wait(lock, [&] { return epoch_.load(std::memory_order_acquire) != seen; });
  }

 private:
  std::atomic<uint64_t> epoch_{0};
  std::mutex mutex_;
  std::condition_variable changed_;
};

}  // namespace frameless::engine
