#pragma once
// A token bucket: `rate` events a second on average, at most `burst` at once. The caller passes
// the time, so tests can drive it without a clock.

#include <algorithm>
#include <chrono>

namespace frameless::net {

class RateLimiter {
 public:
  using Clock = std::chrono::steady_clock;

  RateLimiter(double rate_per_second, double burst) : rate_(rate_per_second), burst_(burst), tokens_(burst) {}

  // True when one more event fits now (and takes it), false when it is over the rate.
  bool allow(Clock::time_point now) {
    if (last_ != Clock::time_point{})
      tokens_ = std::min(burst_, tokens_ + std::chrono::duration<double>(now - last_).count() * rate_);
    last_ = now;
    if (tokens_ < 1.0) return false;
    tokens_ -= 1.0;
    return true;
  }

 private:
  double rate_, burst_, tokens_;
  Clock::time_point last_{};
};

}  // namespace frameless::net
