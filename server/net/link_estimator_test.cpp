#include "net/link_estimator.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace frameless::net {
namespace {

// A recorded ack trace: (seq, bytes, sent at, acked at), as the server saw it.
struct TraceEntry {
  uint32_t seq;
  size_t bytes;
  double sent_s, acked_s;
};

// The trace of back-to-back deltas of `bytes` through a bottleneck of `rate` bytes/s and a
// round trip of `rtt` seconds, `in_flight` of them kept outstanding.
std::vector<TraceEntry> bottleneck_trace(double rate, double rtt, size_t bytes, int count, int in_flight) {
  std::vector<TraceEntry> trace;
  double link_free = 0.0;
  for (int i = 0; i < count; ++i) {
    const double sent = i < in_flight ? 0.0 : trace[size_t(i - in_flight)].acked_s;
    const double done = std::max(sent, link_free) + double(bytes) / rate;
    link_free = done;
    trace.push_back({uint32_t(i + 1), bytes, sent, done + rtt});
  }
  return trace;
}

// Replays a trace in time order: every send and ack at its moment.
void replay(LinkEstimator& link, const std::vector<TraceEntry>& trace, bool app_limited = false) {
  struct Event {
    double t;
    bool ack;
    const TraceEntry* e;
  };
  std::vector<Event> events;
  for (const TraceEntry& e : trace) events.push_back({e.sent_s, false, &e}), events.push_back({e.acked_s, true, &e});
  std::stable_sort(events.begin(), events.end(), [](const Event& a, const Event& b) {
    return a.t != b.t ? a.t < b.t : a.ack && !b.ack;  // an ack frees the send at its moment
  });
  for (const Event& ev : events) {
    if (ev.ack)
      link.acked(ev.e->seq, ev.t);
    else
      link.sent(ev.e->seq, ev.e->bytes, ev.t, app_limited);
  }
}

TEST(LinkEstimator, ABottleneckTraceGivesItsRateAndRoundTrip) {
  struct Case {
    double mbit, rtt_ms;
  } cases[] = {{100, 20}, {20, 50}, {5, 100}, {1000, 0.2}};
  for (const Case& c : cases) {
    const double rate = c.mbit * 1e6 / 8, rtt = c.rtt_ms / 1000;
    LinkEstimator link;
    // Four deltas of a quarter BDP-and-more in flight: the link is busy all the time.
    const size_t bytes = size_t(std::max(rate * rtt / 2, 4096.0));
    auto trace = bottleneck_trace(rate, rtt, bytes, 200, 4);
    replay(link, trace);
    const double end = trace.back().acked_s;
    ASSERT_TRUE(link.rate_bytes_per_s(end) && link.min_rtt_s(end));
    EXPECT_NEAR(*link.rate_bytes_per_s(end) / rate, 1.0, 0.03) << c.mbit << " Mbit/s, " << c.rtt_ms << " ms";
    // The least round trip is the propagation plus one delta's serialization.
    EXPECT_NEAR(*link.min_rtt_s(end), rtt + double(bytes) / rate, 1e-9) << c.mbit << " Mbit/s, " << c.rtt_ms << " ms";
    EXPECT_EQ(link.in_flight_bytes(), 0u);
    EXPECT_TRUE(link.pipe_full()) << "the rate stopped growing";
  }
}

TEST(LinkEstimator, BytesInFlightAreWhatWasSentAndNotYetAcked) {
  LinkEstimator link;
  link.sent(1, 1000, 0.0, false);
  link.sent(2, 2000, 0.001, false);
  link.sent(3, 3000, 0.002, false);
  EXPECT_EQ(link.in_flight_bytes(), 6000u);
  EXPECT_EQ(link.in_flight_deltas(), 3u);
  link.acked(2, 0.05);  // cumulative: 1 and 2
  EXPECT_EQ(link.in_flight_bytes(), 3000u);
  EXPECT_EQ(link.in_flight_deltas(), 1u);
  link.acked(2, 0.06);  // again: nothing more
  link.acked(9, 0.07);  // past what was sent: all
  EXPECT_EQ(link.in_flight_bytes(), 0u);
  ASSERT_TRUE(link.last_rtt_sample());
  EXPECT_DOUBLE_EQ(*link.last_rtt_sample(), 0.07 - 0.002);
}

TEST(LinkEstimator, AnAppLimitedSampleNeverLowersTheRate) {
  const double rate = 20e6 / 8, rtt = 0.05;
  LinkEstimator link;
  auto busy = bottleneck_trace(rate, rtt, 60000, 100, 4);
  replay(link, busy);
  double t = busy.back().acked_s;
  const double before = *link.rate_bytes_per_s(t);
  // Then small deltas now and then: each measures far less than the link can do.
  for (uint32_t i = 0; i < 10; ++i) {
    const uint32_t seq = 101 + i;
    t += 0.03;
    link.sent(seq, 500, t, true);
    link.acked(seq, t + rtt);
    t += rtt;
  }
  ASSERT_LT(t - busy.back().acked_s, LinkEstimator::kRateWindowS);
  EXPECT_DOUBLE_EQ(*link.rate_bytes_per_s(t), before) << "within the rate window the best stands";
  ASSERT_TRUE(link.last_rate_sample());
  EXPECT_LT(*link.last_rate_sample(), before / 10) << "the small deltas did measure less";
}

TEST(LinkEstimator, ARateThatDropsIsFollowedWithinTheWindow) {
  LinkEstimator link;
  const double rtt = 0.02;
  auto fast = bottleneck_trace(100e6 / 8, rtt, 100000, 200, 4);
  replay(link, fast);
  double t0 = fast.back().acked_s;
  // The same link shared four ways from now: a quarter of the rate.
  auto slow = bottleneck_trace(25e6 / 8, rtt, 100000, 200, 4);
  for (auto& e : slow) e.seq += 200, e.sent_s += t0, e.acked_s += t0;
  replay(link, slow);
  const double end = slow.back().acked_s;
  ASSERT_GT(end - t0, LinkEstimator::kRateWindowS * 2);
  EXPECT_NEAR(*link.rate_bytes_per_s(end) / (25e6 / 8), 1.0, 0.05);
}

TEST(WindowedExtreme, KeepsTheExtremeOfItsWindowOnly) {
  WindowedExtreme<true> max(1.0);
  max.add(0.0, 5);
  max.add(0.5, 3);
  EXPECT_EQ(max.get(0.9), 5);
  EXPECT_EQ(max.get(1.2), 3) << "5 expired";
  max.add(1.3, 4);
  EXPECT_EQ(max.get(1.3), 4);
  EXPECT_EQ(max.get(100.0), 4) << "the newest stays, however old";
  WindowedExtreme<false> min(1.0);
  for (int i = 0; i < 5000; ++i) min.add(i * 1e-4, 10 - i * 1e-3);
  EXPECT_NEAR(*min.get(0.5), 10 - 4999e-3, 1e-9);
}

}  // namespace
}  // namespace frameless::net
