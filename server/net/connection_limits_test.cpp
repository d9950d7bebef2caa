#include <gtest/gtest.h>

#include "net/connection_slots.h"
#include "net/rate_limiter.h"

namespace frameless::net {
namespace {

TEST(ConnectionSlots, LimitsInTotalAndPerAddress) {
  ConnectionSlots slots(3, 2);
  ConnectionSlots::Refusal why;
  auto a1 = slots.take("10.0.0.1", &why);
  auto a2 = slots.take("10.0.0.1", &why);
  EXPECT_TRUE(a1 && a2);
  auto a3 = slots.take("10.0.0.1", &why);
  EXPECT_FALSE(a3);
  EXPECT_EQ(why, ConnectionSlots::Refusal::per_address);
  auto b1 = slots.take("10.0.0.2", &why);
  EXPECT_TRUE(b1);
  auto b2 = slots.take("10.0.0.2", &why);
  EXPECT_FALSE(b2);
  EXPECT_EQ(why, ConnectionSlots::Refusal::total);
  EXPECT_EQ(slots.open(), 3u);
  a1 = {};  // given back
  EXPECT_EQ(slots.open(), 2u);
  EXPECT_EQ(slots.open_from("10.0.0.1"), 1u);
  auto a4 = slots.take("10.0.0.1", &why);
  EXPECT_TRUE(a4);
}

TEST(ConnectionSlots, MovedSlotsCountOnce) {
  ConnectionSlots slots(10, 10);
  {
    auto s = slots.take("x");
    ConnectionSlots::Slot moved = std::move(s);
    ConnectionSlots::Slot again;
    again = std::move(moved);
    EXPECT_EQ(slots.open(), 1u);
  }
  EXPECT_EQ(slots.open(), 0u);
  EXPECT_EQ(slots.open_from("x"), 0u);
}

TEST(RateLimiter, BurstThenRate) {
  using namespace std::chrono_literals;
  RateLimiter r(10, 5);  // 10 a second, 5 at once
  auto t = RateLimiter::Clock::time_point{} + 1h;
  int allowed = 0;
  for (int i = 0; i < 20; ++i) allowed += r.allow(t);
  EXPECT_EQ(allowed, 5);
  EXPECT_FALSE(r.allow(t + 50ms));  // half a token
  EXPECT_TRUE(r.allow(t + 100ms));  // one token
  // A long pause refills only up to the burst.
  allowed = 0;
  for (int i = 0; i < 20; ++i) allowed += r.allow(t + 100s);
  EXPECT_EQ(allowed, 5);
}

}  // namespace
}  // namespace frameless::net
