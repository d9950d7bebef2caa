#pragma once
// What one client's link delivers, estimated from its acks as BBR does (Cardwell et al., "BBR:
// Congestion-Based Congestion Control", ACM Queue 14(5), 2016): each ack gives a delivery-rate
// sample (bytes acknowledged over the time they took) and a round-trip sample; the bottleneck
// rate is the highest rate of a recent window, the propagation round trip the lowest RTT of a
// longer one. Their product, the bandwidth-delay product, is what the link holds in flight
// without a queue; more only waits in a buffer somewhere (the kernel's, a router's).
//
// No clock of its own: callers pass the time (seconds, any origin), so recorded ack traces
// replay exactly in tests. Memory is bounded: one record per unacknowledged delta (the stream
// caps how many) and filters of at most kMaxSamples entries.

#include <cstddef>
#include <cstdint>
#include <deque>
#include <optional>

namespace frameless::net {

// The extreme of the samples in a sliding time window: a monotone deque (Nichols' windowed
// min/max filter, as Linux's tcp_bbr uses), O(1) amortised per sample.
template <bool kMax>
class WindowedExtreme {
 public:
  explicit WindowedExtreme(double window_s) : window_s_(window_s) {}
  void add(double now_s, double value) {
    while (!samples_.empty() && (kMax ? samples_.back().value <= value : samples_.back().value >= value))
      samples_.pop_back();
    samples_.push_back({now_s, value});
    if (samples_.size() > kMaxSamples) samples_.pop_front();
    expire(now_s);
  }
  std::optional<double> get(double now_s) {
    expire(now_s);
    if (samples_.empty()) return std::nullopt;
    return samples_.front().value;
  }
  // Forgets the samples before t (the newest stays): a fresh measurement replaces them.
  void forget_before(double t) {
    while (samples_.size() > 1 && samples_.front().time_s < t) samples_.pop_front();
  }
  // When the extreme get() gives was sampled.
  std::optional<double> time_of_extreme(double now_s) {
    expire(now_s);
    if (samples_.empty()) return std::nullopt;
    return samples_.front().time_s;
  }
  static constexpr size_t kMaxSamples = 1024;

 private:
  void expire(double now_s) {
    // The newest sample stays even when old: an estimate from the last acks beats none.
    while (samples_.size() > 1 && samples_.front().time_s < now_s - window_s_) samples_.pop_front();
  }
  struct Sample {
    double time_s, value;
  };
  double window_s_;
  std::deque<Sample> samples_;
};

class LinkEstimator {
 public:
  // Rates are kept this long (BBR keeps 10 round trips; a fixed window behaves the same on a
  // loopback RTT of microseconds), round trips this long (BBR: 10 s).
  static constexpr double kRateWindowS = 1.5;
  static constexpr double kRttWindowS = 10.0;

  // A delta of `bytes` handed to the socket. app_limited: the sender had nothing more to send
  // (the delta held every change), so the rate its ack measures may be below the link's.
  void sent(uint32_t seq, size_t bytes, double now_s, bool app_limited);
  // The client acknowledged every delta up to seq (acks are cumulative). Unknown seqs are ignored.
  void acked(uint32_t seq, double now_s);
  std::optional<double> rate_bytes_per_s(double now_s) { return rate_.get(now_s); }
  std::optional<double> min_rtt_s(double now_s) { return rtt_.get(now_s); }
  // The least round trip is measured afresh from t on (after a drain: BBR's ProbeRTT).
  void restart_rtt_from(double t) { rtt_.forget_before(t); }
  // How long ago the least round trip was measured (none: never).
  std::optional<double> min_rtt_age_s(double now_s) {
    std::optional<double> at = rtt_.time_of_extreme(now_s);
    if (!at) return std::nullopt;
    return now_s - *at;
  }
  // rate x min RTT; nothing before the first ack.
  std::optional<double> bdp_bytes(double now_s);
  size_t in_flight_bytes() const { return in_flight_bytes_; }
  size_t in_flight_deltas() const { return records_.size(); }
  // Whether the rate stopped growing (BBR's "full pipe": three round trips without 25% more).
  bool pipe_full() const { return pipe_full_; }
  uint64_t round_trips() const { return round_count_; }
  // The newest samples, for the client's stats and the tests.
  std::optional<double> last_rate_sample() const { return last_rate_; }
  std::optional<double> last_rtt_sample() const { return last_rtt_; }

 private:
  struct Record {
    uint32_t seq;
    size_t bytes;
    double sent_s;
    uint64_t delivered;      // bytes acknowledged when it was sent
    double delivered_s;      // time of the latest ack then
    double first_sent_s;     // send time of the delta that ack acknowledged
    bool app_limited;
  };
  std::deque<Record> records_;
  size_t in_flight_bytes_ = 0;
  uint64_t delivered_ = 0;
  double delivered_s_ = 0.0, first_sent_s_ = 0.0;
  WindowedExtreme<true> rate_{kRateWindowS};
  WindowedExtreme<false> rtt_{kRttWindowS};
  std::optional<double> last_rate_, last_rtt_;
  // Round trips, counted as BBR does: a round ends when a delta sent after its start is acked.
  uint64_t round_count_ = 0, next_round_delivered_ = 0;
  double full_rate_ = 0.0;
  int rounds_without_growth_ = 0;
  bool pipe_full_ = false;
};

}  // namespace frameless::net
