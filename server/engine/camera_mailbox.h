#pragma once
// The newest camera of a View, written by whoever steers (network threads) and read by render
// threads without ever blocking them: a sequence lock over relaxed atomic words, so readers
// retry instead of waiting and the scheme is clean under ThreadSanitizer.

#include <array>
#include <atomic>
#include <cstdint>
#include <mutex>

#include "scene/camera.h"

namespace frameless::engine {

// A camera and the sequence number its sender gave it (0 for the scene's own).
struct CameraState {
  CameraSpec spec;
  uint32_t sequence = 0;
};

class CameraMailbox {
 public:
  explicit CameraMailbox(const CameraState& initial) { store(initial); }

  // Any thread. Writers are serialized among themselves; readers never wait for them.
  void store(const CameraState& state);
  // Any thread; lock-free (retries while a store is half done). `version`, when given, gets
  // the version of exactly the camera returned (version() read beside load() may be newer).
  CameraState load(uint64_t* version = nullptr) const;
  // Changes with every store: a cheap "is there a newer camera" check.
  uint64_t version() const { return version_.load(std::memory_order_acquire); }

 private:
  static constexpr size_t kWords = 11;  // eye, look_at, up, fov, sequence
  std::mutex writer_mutex_;
  std::atomic<uint64_t> version_{0};
  std::array<std::atomic<uint32_t>, kWords> words_{};
};

}  // namespace frameless::engine
