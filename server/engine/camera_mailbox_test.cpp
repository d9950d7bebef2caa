#include "engine/camera_mailbox.h"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace frameless::engine {
namespace {

CameraState numbered(uint32_t n) {
  float f = float(n);
  return {{.eye = {f, f, f}, .look_at = {f, f, f + 1}, .up = {0, 1, 0}, .fov_degrees = 10.0f + float(n % 100)}, n};
}

TEST(CameraMailbox, ReadersAlwaysSeeOneWholeCamera) {
  CameraMailbox mailbox(numbered(0));
  std::atomic<bool> done{false};
  std::atomic<uint64_t> torn{0}, reads{0};
  auto reader = [&] {
    uint32_t last = 0;
    while (!done.load()) {
      CameraState s = mailbox.load();
      float f = float(s.sequence);
      bool whole = s.spec.eye == glm::vec3(f) && s.spec.look_at.z == f + 1 &&
                   s.spec.fov_degrees == 10.0f + float(s.sequence % 100);
      torn += !whole;
      EXPECT_GE(s.sequence, last) << "cameras never go back in time";
      last = s.sequence;
      ++reads;
    }
  };
  std::thread r1(reader), r2(reader);
  std::thread w2([&] {
    for (uint32_t n = 1; n <= 20000; ++n) mailbox.store(numbered(n));
  });
  w2.join();
  done = true;
  r1.join();
  r2.join();
  EXPECT_EQ(torn.load(), 0u) << "of " << reads.load() << " reads";
  EXPECT_EQ(mailbox.load().sequence, 20000u);
}

TEST(CameraMailbox, VersionChangesWithEveryStore) {
  CameraMailbox mailbox(numbered(1));
  uint64_t v = mailbox.version();
  mailbox.store(numbered(2));
  EXPECT_NE(mailbox.version(), v);
  EXPECT_EQ(mailbox.version() % 2, 0u) << "even between stores";
}

}  // namespace
}  // namespace frameless::engine
