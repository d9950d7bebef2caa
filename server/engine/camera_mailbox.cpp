#include "engine/camera_mailbox.h"

#include <bit>

namespace frameless::engine {
namespace {

std::array<uint32_t, 11> to_words(const CameraState& s) {
  const CameraSpec& c = s.spec;
  float f[10] = {c.eye.x, c.eye.y, c.eye.z, c.look_at.x, c.look_at.y, c.look_at.z, c.up.x, c.up.y, c.up.z, c.fov_degrees};
  std::array<uint32_t, 11> w{};
  for (int i = 0; i < 10; ++i) w[size_t(i)] = std::bit_cast<uint32_t>(f[i]);
  w[10] = s.sequence;
  return w;
}

CameraState from_words(const std::array<uint32_t, 11>& w) {
  auto f = [&](int i) { return std::bit_cast<float>(w[size_t(i)]); };
  CameraState s;
  s.spec.eye = {f(0), f(1), f(2)};
  s.spec.look_at = {f(3), f(4), f(5)};
  s.spec.up = {f(6), f(7), f(8)};
  s.spec.fov_degrees = f(9);
  s.sequence = w[10];
  return s;
}

}  // namespace

void CameraMailbox::store(const CameraState& state) {
  std::array<uint32_t, kWords> w = to_words(state);
  std::lock_guard lock(writer_mutex_);
  uint64_t v = version_.load(std::memory_order_relaxed);
  version_.store(v + 1, std::memory_order_relaxed);  // odd: a store is under way
  std::atomic_thread_fence(std::memory_order_release);
  for (size_t i = 0; i < kWords; ++i) words_[i].store(w[i], std::memory_order_relaxed);
  version_.store(v + 2, std::memory_order_release);
}

CameraState CameraMailbox::load(uint64_t* version) const {
  std::array<uint32_t, kWords> w{};
  for (;;) {
    uint64_t before = version_.load(std::memory_order_acquire);
    if (before & 1) continue;
    for (size_t i = 0; i < kWords; ++i) w[i] = words_[i].load(std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_acquire);
    if (version_.load(std::memory_order_relaxed) == before) {
      if (version) *version = before;
      return from_words(w);
    }
  }
}

}  // namespace frameless::engine
