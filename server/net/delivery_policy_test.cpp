#include "net/delivery_policy.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <deque>
#include <functional>
#include <vector>

#include "net/protocol.h"

namespace frameless::net {
namespace {

// The policy against a simulated bottleneck: `rate` bytes/s, a FIFO queue before it, then
// `rtt` of propagation there and back. The sender always has changes to send (a moving
// camera), so each delta is as big as the budget.
struct Simulation {
  double rate, rtt;
  DeliveryPolicy policy{kMaxUnackedDeltas};
  struct InFlight {
    uint32_t seq;
    double acked_s;
  };
  std::deque<InFlight> in_flight;
  double link_free = 0.0;
  uint32_t seq = 0;
  // What the run saw.
  size_t most_in_flight = 0;
  size_t most_allowed = 0;
  double bytes_delivered_late = 0.0;  // bytes acked after `measure_from`
  std::vector<double> queue_delays;   // per delta sent after `measure_from`
  double measure_from = 0.0;
  bool acking = true;
  // 0: the sender always has changes (each delta the budget). Else the bytes of change the
  // source makes per second at time t: a delta carries what accrued, up to the budget, at most
  // one per kPoll, and counts as app-limited when it carried all of it.
  std::function<double(double)> source;
  static constexpr double kPoll = 0.008;
  double accrued = 0.0, last_delta_s = -1.0;
  size_t deltas_cut = 0, deltas_whole = 0;  // after measure_from
  size_t busy_polls = 0, polls = 0;         // after measure_from

  void run(double until_s, double step_s = 0.0005) {
    for (double t = 0.0; t < until_s; t += step_s) {
      while (acking && !in_flight.empty() && in_flight.front().acked_s <= t) {
        policy.acked(in_flight.front().seq, in_flight.front().acked_s);
        in_flight.pop_front();
      }
      if (source) {
        accrued += source(t) * step_s;
        if (t - last_delta_s < kPoll) continue;
        last_delta_s = t;
        if (t >= measure_from) ++polls, busy_polls += policy.link_busy(t);
        if (accrued < 1.0 || !policy.may_send(t)) continue;
        const size_t budget = policy.delta_budget_bytes(t);
        const size_t bytes = size_t(std::min(accrued, double(budget)));
        const bool whole = bytes >= size_t(accrued);
        accrued -= double(bytes);
        if (t >= measure_from) ++(whole ? deltas_whole : deltas_cut);
        const double start = std::max(t, link_free);
        link_free = start + double(bytes) / rate;
        policy.sent(++seq, bytes, t, whole);
        in_flight.push_back({seq, link_free + rtt});
        continue;
      }
      while (policy.may_send(t)) {
        const size_t bytes = policy.delta_budget_bytes(t);
        const size_t window = policy.window_bytes(t);
        const double start = std::max(t, link_free);
        const double done = start + double(bytes) / rate;
        link_free = done;
        policy.sent(++seq, bytes, t, false);
        in_flight.push_back({seq, done + rtt});
        most_in_flight = std::max(most_in_flight, policy.link().in_flight_bytes());
        most_allowed = std::max(most_allowed, std::max(window + bytes, 2 * bytes));
        if (t >= measure_from) queue_delays.push_back(start - t), bytes_delivered_late += double(bytes);
      }
    }
  }
  double quantile(double q) {
    std::vector<double> v = queue_delays;
    std::sort(v.begin(), v.end());
    return v.empty() ? 0.0 : v[size_t(q * double(v.size() - 1))];
  }
};

struct Link {
  double mbit, rtt_ms;
};
constexpr Link kLinks[] = {{100, 20}, {20, 50}, {5, 100}, {1000, 0.1}};

TEST(DeliveryPolicy, FillsTheLinkWithoutAQueueOnEveryLink) {
  for (const Link& l : kLinks) {
    Simulation sim{l.mbit * 1e6 / 8, l.rtt_ms / 1000};
    sim.measure_from = 4.0;
    sim.run(8.0);
    const std::string link = std::to_string(int(l.mbit)) + " Mbit/s, " + std::to_string(l.rtt_ms) + " ms";
    // Throughput: what was sent after the start-up over the time, against the link's rate.
    const double throughput = sim.bytes_delivered_late / (8.0 - sim.measure_from);
    EXPECT_GT(throughput / sim.rate, 0.9) << link;
    // Queueing: a delta waits behind at most a quarter BDP and two deltas' worth.
    const double bound = 0.3 * sim.rtt + 3.2 * DeliveryPolicy::kDeltaInterval;
    EXPECT_LE(sim.quantile(0.95), bound) << link << ": p95 queue delay " << sim.quantile(0.95) << " s";
    // The estimates.
    ASSERT_TRUE(sim.policy.link().rate_bytes_per_s(8.0)) << link;
    EXPECT_NEAR(*sim.policy.link().rate_bytes_per_s(8.0) / sim.rate, 1.0, 0.1) << link;
    EXPECT_NEAR(*sim.policy.link().min_rtt_s(8.0), sim.rtt, 0.2 * sim.rtt + DeliveryPolicy::kDeltaInterval) << link;
  }
}

TEST(DeliveryPolicy, TheBytesInFlightNeverExceedTheWindow) {
  for (const Link& l : kLinks) {
    Simulation sim{l.mbit * 1e6 / 8, l.rtt_ms / 1000};
    sim.run(4.0);
    EXPECT_LE(sim.most_in_flight, sim.most_allowed) << l.mbit << " Mbit/s";
    // And the window is about one bandwidth-delay product, not the kernel's megabytes (the
    // least round trip a delta measures includes its own serialization).
    const double bdp = sim.rate * (sim.rtt + DeliveryPolicy::kDeltaInterval);
    const size_t window = sim.policy.window_bytes(4.0);
    EXPECT_LE(double(window), 1.25 * 1.1 * bdp + 1.1 * sim.rate * DeliveryPolicy::kDeltaInterval + 1.0)
        << l.mbit << " Mbit/s";
  }
}

TEST(DeliveryPolicy, AClientThatStopsAckingGetsNothingMoreAndHoldsOnlyItsWindow) {
  Simulation sim{20e6 / 8, 0.05};
  sim.run(3.0);
  const size_t window = sim.policy.window_bytes(3.0);
  const size_t budget = sim.policy.delta_budget_bytes(3.0);
  const uint32_t sent_before = sim.seq;
  sim.acking = false;
  sim.link_free = 0.0;
  // Ten more seconds without an ack: at most the window's worth more, then nothing.
  Simulation& s = sim;
  for (double t = 3.0; t < 13.0; t += 0.001)
    while (s.policy.may_send(t)) s.policy.sent(++s.seq, s.policy.delta_budget_bytes(t), t, false);
  EXPECT_LE(sim.seq - sent_before, kMaxUnackedDeltas);
  EXPECT_LE(sim.policy.link().in_flight_bytes(), window + budget * kMaxUnackedDeltas);
  EXPECT_FALSE(sim.policy.may_send(13.0));
}

TEST(DeliveryPolicy, BeforeAnyAckTwoSmallDeltasMayGo) {
  DeliveryPolicy policy(kMaxUnackedDeltas);
  EXPECT_TRUE(policy.may_send(0.0));
  EXPECT_EQ(policy.delta_budget_bytes(0.0), DeliveryPolicy::kInitialWindowBytes / 2);
  policy.sent(1, policy.delta_budget_bytes(0.0), 0.0, false);
  EXPECT_TRUE(policy.may_send(0.0));
  policy.sent(2, policy.delta_budget_bytes(0.0), 0.0, false);
  EXPECT_FALSE(policy.may_send(0.0)) << "the initial window is full";
  nlohmann::json report = policy.report(0.0);
  EXPECT_TRUE(report["rate_mbit_per_s"].is_null());
  EXPECT_EQ(report["in_flight_bytes"], DeliveryPolicy::kInitialWindowBytes);
}

// A stream whose deltas carried all there was (app-limited) has an estimate that is only a floor:
// when its changes grow past it on a link with room, the budget probes above it and the estimate
// follows, so the deltas are soon whole again, and the link is never called busy (no JPEG).
TEST(DeliveryPolicy, AnAppLimitedEstimateRisesWhenTheChangesGrowAndTheLinkHasRoom) {
  Simulation sim{100e6 / 8, 0.020};
  sim.source = [](double t) { return t < 3.0 ? 0.5e6 : 3e6; };  // bytes/s: 4, then 24 Mbit/s
  sim.measure_from = 4.0;
  sim.run(7.0);
  EXPECT_LT(double(sim.deltas_cut), 0.1 * double(sim.deltas_cut + sim.deltas_whole))
      << sim.deltas_cut << " of " << sim.deltas_cut + sim.deltas_whole << " deltas cut a second after the jump";
  EXPECT_GE(*sim.policy.link().rate_bytes_per_s(7.0), 3e6 * 0.9) << "the estimate followed the source";
  EXPECT_LT(double(sim.busy_polls), 0.1 * double(sim.polls)) << sim.busy_polls << " of " << sim.polls << " busy";
}

// On a link slower than the changes, deltas fill the budget and take most of a delta interval to
// serialize: the link is busy (JPEG may go while moving).
TEST(DeliveryPolicy, ALinkSlowerThanTheChangesIsBusy) {
  for (const Link& l : {Link{5, 100}, Link{20, 50}}) {
    Simulation sim{l.mbit * 1e6 / 8, l.rtt_ms / 1000};
    sim.source = [](double) { return 10e6; };  // 80 Mbit/s of change
    sim.measure_from = 3.0;
    sim.run(6.0);
    EXPECT_GT(double(sim.busy_polls), 0.9 * double(sim.polls)) << l.mbit << " Mbit/s: " << sim.busy_polls << " of "
                                                               << sim.polls << " busy";
    EXPECT_GT(sim.deltas_cut, sim.deltas_whole) << l.mbit << " Mbit/s";
  }
}

// The JPEG quality while moving follows what lossy deltas did with their budget: lower while they
// leave much of the change unsent, higher while they carry all of it with room to spare, never
// off its ladder, and one odd delta moves nothing.
TEST(DeliveryPolicy, MovingJpegQualityFollowsWhatTheBudgetCarries) {
  DeliveryPolicy policy(kMaxUnackedDeltas);
  const auto& ladder = DeliveryPolicy::kMovingJpegQualities;
  EXPECT_EQ(policy.moving_jpeg_quality(), ladder[DeliveryPolicy::kFirstQualityStep]);
  // Half the change left out, each time: down a step every kQualityVotes deltas, to the bottom.
  std::vector<int> seen;
  for (int i = 0; i < 20; ++i) {
    policy.lossy_sent(50, 100, 10000, 10000);
    seen.push_back(policy.moving_jpeg_quality());
  }
  EXPECT_EQ(seen[DeliveryPolicy::kQualityVotes - 2], ladder[DeliveryPolicy::kFirstQualityStep])
      << "fewer than kQualityVotes deltas moved it";
  EXPECT_EQ(seen[DeliveryPolicy::kQualityVotes - 1], ladder[DeliveryPolicy::kFirstQualityStep - 1]);
  EXPECT_EQ(seen.back(), ladder[0]) << "it stays on its ladder";
  // Alternating verdicts: no step.
  for (int i = 0; i < 20; ++i) {
    policy.lossy_sent(50, 100, 10000, 10000);
    policy.lossy_sent(100, 100, 1000, 10000);
  }
  EXPECT_EQ(policy.moving_jpeg_quality(), ladder[0]) << "alternating deltas moved it";
  // All of it in a tenth of the budget: up to the top.
  for (int i = 0; i < 30; ++i) policy.lossy_sent(100, 100, 1000, 10000);
  EXPECT_EQ(policy.moving_jpeg_quality(), ladder[std::size(ladder) - 1]);
  // All of it, using most of the budget: where it is (the right quality).
  for (int i = 0; i < 30; ++i) policy.lossy_sent(100, 100, 9000, 10000);
  EXPECT_EQ(policy.moving_jpeg_quality(), ladder[std::size(ladder) - 1]);
  // A little left out (under kLeftOutForLower): no change either.
  for (int i = 0; i < 30; ++i) policy.lossy_sent(90, 100, 10000, 10000);
  EXPECT_EQ(policy.moving_jpeg_quality(), ladder[std::size(ladder) - 1]);
  policy.lossy_sent(0, 0, 0, 10000);  // nothing changed: no verdict, no crash
}

}  // namespace
}  // namespace frameless::net
