#include "net/link_estimator.h"

#include <algorithm>

namespace frameless::net {

void LinkEstimator::sent(uint32_t seq, size_t bytes, double now_s, bool app_limited) {
  // Sent into an idle link: its delivery interval starts now, not at an ack long ago.
  if (records_.empty()) delivered_s_ = first_sent_s_ = now_s;
  records_.push_back({seq, bytes, now_s, delivered_, delivered_s_, first_sent_s_, app_limited});
  in_flight_bytes_ += bytes;
}

void LinkEstimator::acked(uint32_t seq, double now_s) {
  std::optional<Record> newest;
  while (!records_.empty() && records_.front().seq <= seq) {
    const Record& r = records_.front();
    delivered_ += r.bytes;
    in_flight_bytes_ -= r.bytes;
    delivered_s_ = now_s;
    first_sent_s_ = r.sent_s;
    newest = r;
    records_.pop_front();
  }
  if (!newest) return;
  const Record& r = *newest;
  last_rtt_ = std::max(now_s - r.sent_s, 0.0);
  rtt_.add(now_s, *last_rtt_);
  // The delivery rate over the longer of the send and the ack intervals (BBR's rule: a burst of
  // acks compressed on the way back must not read as a faster link).
  const double send_interval = r.sent_s - r.first_sent_s;
  const double ack_interval = now_s - r.delivered_s;
  const double interval = std::max(send_interval, ack_interval);
  if (interval > 0.0) {
    const double rate = double(delivered_ - r.delivered) / interval;
    last_rate_ = rate;
    // An app-limited sample says the link carried at least this much: it may raise the
    // estimate, never lower it by crowding out the window's higher samples.
    const std::optional<double> best = rate_.get(now_s);
    if (!r.app_limited || !best || rate >= *best) rate_.add(now_s, rate);
  }
  // Round trips, and whether the rate still grows: three rounds without 25% more is a full pipe.
  if (r.delivered >= next_round_delivered_) {
    next_round_delivered_ = delivered_;
    ++round_count_;
    if (!r.app_limited && !pipe_full_) {
      const double best = rate_.get(now_s).value_or(0.0);
      if (best >= full_rate_ * 1.25) {
        full_rate_ = best;
        rounds_without_growth_ = 0;
      } else if (++rounds_without_growth_ >= 3) {
        pipe_full_ = true;
      }
    }
  }
}

std::optional<double> LinkEstimator::bdp_bytes(double now_s) {
  std::optional<double> rate = rate_.get(now_s), rtt = rtt_.get(now_s);
  if (!rate || !rtt) return std::nullopt;
  return *rate * *rtt;
}

}  // namespace frameless::net
