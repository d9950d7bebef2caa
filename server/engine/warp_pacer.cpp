#include "engine/warp_pacer.h"

#include <algorithm>

namespace frameless::engine {

bool WarpPacer::paused() const { return warps_ >= 3 && std::min({recent_[0], recent_[1], recent_[2]}) > kSlowWarp; }

bool WarpPacer::may_warp(Clock::time_point now) const {
  if (paused() && now < retry_at_) return false;
  return now - last_end_ >= 3 * recent_[(warps_ + 2) % 3];
}

void WarpPacer::warped(Clock::time_point start, Clock::time_point end) {
  last_end_ = end;
  recent_[warps_++ % 3] = end - start;
  if (paused()) {
    retry_at_ = end + retry_wait_;
    retry_wait_ = std::min<Clock::duration>(2 * retry_wait_, kLastRetry);
  } else {
    retry_wait_ = kFirstRetry;
  }
}

}  // namespace frameless::engine
