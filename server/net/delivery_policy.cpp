#include "net/delivery_policy.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <iterator>

namespace frameless::net {

size_t DeliveryPolicy::window_bytes(double now_s) {
  const std::optional<double> bdp = link_.bdp_bytes(now_s);
  if (!bdp) return kInitialWindowBytes;
  const double gain = link_.pipe_full() ? kSteadyGain : kStartupGain;
  const double window = gain * *bdp + double(delta_budget_bytes(now_s));
  return size_t(std::min(window, 1e12));
}

size_t DeliveryPolicy::delta_budget_bytes(double now_s) {
  // While the round trip is measured afresh, deltas are small: a sample is then the round trip
  // and not a big delta's serialization.
  if (probe_rtt_until_ && now_s < *probe_rtt_until_) return kMinDeltaBytes;
  const std::optional<double> rate = link_.rate_bytes_per_s(now_s);
  if (!rate) return kInitialWindowBytes / 2;
  // On a link that carries every delta at once the estimate is only what was sent: probe above
  // it. On a busy one, no more than it carries in kDeltaInterval (more would only queue, and
  // its round trips, serialization included, would inflate the least round trip).
  const double gain = link_busy(now_s) ? 1.0 : kSteadyGain;
  return size_t(std::clamp(gain * *rate * kDeltaInterval, double(kMinDeltaBytes), 1e12));
}

void DeliveryPolicy::acked(uint32_t seq, double now_s) {
  const std::optional<double> before = link_.last_rtt_sample();
  link_.acked(seq, now_s);
  const std::optional<double> least = link_.min_rtt_s(now_s), newest = link_.last_rtt_sample();
  if (probe_rtt_until_ || now_s < calm_until_s_) return;  // a drain, or the catch-up after one
  if (least && newest && newest != before && *newest > *least + kBusyRttExcess) busy_until_s_ = now_s + kBusyHoldS;
}

bool DeliveryPolicy::probing_rtt(double now_s) {
  if (probe_rtt_until_) {
    if (now_s < *probe_rtt_until_) return true;
    // What the drain measured is the least round trip now, even if more than before: the old
    // one may have been another flow's empty queue, long gone.
    link_.restart_rtt_from(probe_rtt_started_);
    // What waited through the drain goes next, in deltas whose round trips are their own
    // serialization, not a busy link: those round trips do not mark it busy.
    calm_until_s_ = now_s + std::max(kProbeRttS, link_.min_rtt_s(now_s).value_or(0.0)) +
                    link_.min_rtt_s(now_s).value_or(0.0);
    probe_rtt_until_.reset();
    return false;
  }
  const std::optional<double> age = link_.min_rtt_age_s(now_s);
  if (age && *age > kProbeRttIntervalS) {
    probe_rtt_started_ = now_s;
    probe_rtt_until_ = now_s + std::max(kProbeRttS, link_.min_rtt_s(now_s).value_or(0.0));
    return true;
  }
  return false;
}

bool DeliveryPolicy::may_send(double now_s) {
  const size_t deltas = link_.in_flight_deltas();
  if (deltas >= max_in_flight_) return false;
  if (probing_rtt(now_s)) return deltas == 0;  // one small delta at a time: the queue drains
  if (deltas < kAlwaysInFlight) return true;
  // Under the window before it goes (it may end up to a delta past it): a delta's own
  // serialization is part of its round trip, so the pipe holds a BDP and the delta being sent.
  return link_.in_flight_bytes() < window_bytes(now_s);
}

void DeliveryPolicy::lossy_sent(size_t chunks_sent, size_t chunks_changed, size_t bytes, size_t budget_bytes) {
  if (chunks_changed == 0) return;
  const double left_out = 1.0 - double(chunks_sent) / double(chunks_changed);
  const int vote = left_out > kLeftOutForLower                                            ? -1
                   : left_out == 0.0 && double(bytes) <= kUsedForHigher * double(budget_bytes) ? 1
                                                                                             : 0;
  if (vote == 0 || (quality_votes_ != 0 && (vote > 0) != (quality_votes_ > 0))) quality_votes_ = 0;
  quality_votes_ += vote;
  const size_t last_step = std::size(kMovingJpegQualities) - 1;
  if (std::abs(quality_votes_) < kQualityVotes) return;
  if (quality_votes_ < 0 && quality_step_ > 0) --quality_step_;
  if (quality_votes_ > 0 && quality_step_ < last_step) ++quality_step_;
  quality_votes_ = 0;
}

nlohmann::json DeliveryPolicy::report(double now_s) {
  auto or_null = [](std::optional<double> v, double scale) -> nlohmann::json {
    if (!v) return nullptr;
    return std::round(*v * scale * 10.0) / 10.0;
  };
  return {{"rate_mbit_per_s", or_null(link_.rate_bytes_per_s(now_s), 8e-6)},
          {"min_rtt_ms", or_null(link_.min_rtt_s(now_s), 1e3)},
          {"in_flight_bytes", link_.in_flight_bytes()},
          {"window_bytes", window_bytes(now_s)},
          {"delta_budget_bytes", delta_budget_bytes(now_s)},
          {"probing", !link_.pipe_full()},
          {"probing_rtt", probe_rtt_until_.has_value()}};
}

}  // namespace frameless::net
