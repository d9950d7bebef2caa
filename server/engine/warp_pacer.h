#pragma once
// When a frameless View may warp its points into a new camera (engine/reprojection), from how
// long its last warps took. Warps take at most a quarter of one thread's time (a warp may start
// once three times the last one's length has passed since it ended), and pause while even the
// fastest of the last three took longer than kSlowWarp: then a warp, and the whole-image delta it
// makes, cannot keep up with a camera moving at the display rate (the motion benchmark measured
// it worse than tracing alone at 1280x720: RMS 12.6-13.9 against 12.1-12.4). A paused View tries
// one warp after 1 s, then 2, 4, ... 64 s while they stay slow, so that warps slowed by a spike
// of load on the machine do not end warping for the View's life. Times are given, not read, so
// that the rule can be tested without a clock.

#include <chrono>
#include <cstdint>

namespace frameless::engine {

class WarpPacer {
 public:
  using Clock = std::chrono::steady_clock;
  static constexpr std::chrono::milliseconds kSlowWarp{12};
  static constexpr std::chrono::seconds kFirstRetry{1}, kLastRetry{64};

  // Whether a warp may start now.
  bool may_warp(Clock::time_point now) const;
  // A warp ran from start to end.
  void warped(Clock::time_point start, Clock::time_point end);
  // The last three warps were all slow: warps are paused but for a retry now and then.
  bool paused() const;

 private:
  Clock::time_point last_end_{};
  Clock::duration recent_[3]{};
  uint32_t warps_ = 0;
  Clock::time_point retry_at_{};
  Clock::duration retry_wait_{kFirstRetry};
};

}  // namespace frameless::engine
