#pragma once
// What one client is sent, when, and how big (proto/PROTOCOL.md, "Flow control"): the delivery
// policy, in one place. The link's rate and round trip come from the client's acks
// (LinkEstimator); from them:
//
// - when: a delta goes while the bytes in flight stay under the window, about one
//   bandwidth-delay product (BBR's gain over it while the rate still grows, 1.25 after, so the
//   estimate can rise when the link gets faster) plus one delta. Bytes past the window would
//   only queue (in the kernel's send buffer or the link's), where nothing can replace them with
//   newer pixels; held here, they are chosen when the link can take them.
// - what: a delta holds what the link carries in kDeltaInterval, the tiles that changed most
//   since this client last got them first (DeltaStream), so its age is about a round trip plus
//   its own serialization, however slow the link, instead of growing with it.
// - how much: on a link that is not busy (below), the budget is 1.25 times what the link was
//   seen to carry in kDeltaInterval, so a stream whose changes grow past what it sent before
//   probes for more and its estimate follows (an estimate from deltas that carried all there
//   was is only a floor); on a busy link, what it carries.
// - how compressed: JPEG while moving only when the link is busy (the newest round trip is more
//   than half a delta interval over the least: deltas queue or take long to serialize); on a
//   link that carries every delta at once, the client's own encoding, whatever the estimate.
//   A client that takes JPEG while moving gets it at a quality the link allows,
//   a step down while lossy deltas still leave much of the change unsent (while the camera
//   moves, a picture current everywhere is worth more than a sharp one in places), a step up
//   while they carry all of it in half their budget.
//
// A client that stops acking has its window fill and gets nothing more; what changes meanwhile
// coalesces. Time is passed in (seconds, any origin), so tests replay recorded traces.

#include <cstddef>
#include <cstdint>
#include <limits>

#include <nlohmann/json.hpp>

#include "net/link_estimator.h"

namespace frameless::net {

class DeliveryPolicy {
 public:
  // A delta carries about this much of the link's time: at 20 Mbit/s, 83 kB; on loopback, all.
  static constexpr double kDeltaInterval = 1.0 / 30.0;
  // The smallest delta budget and the window before the first ack measured anything.
  static constexpr size_t kMinDeltaBytes = 2 * 1024;
  static constexpr size_t kInitialWindowBytes = 64 * 1024;
  // BBR's gains on the bandwidth-delay product: 2/ln 2 while the rate still grows (it doubles
  // each round trip), 1.25 once it stopped (it probes for a quarter more each round).
  static constexpr double kStartupGain = 2.885;
  static constexpr double kSteadyGain = 1.25;
  // Deltas in flight at once are also capped by count (the hello's max_unacked), and two may
  // always be in flight (but while ProbeRTT drains), so a link with a long reply path pipelines.
  static constexpr uint32_t kAlwaysInFlight = 2;
  // BBR's ProbeRTT: when the least round trip is this old, keep one small delta in flight for
  // kProbeRttS (or a round trip, if longer), so the queue drains and the round trip is measured
  // afresh. Without it, clients sharing a line each take the others' queue for their propagation
  // delay, keep a window that big, and the queue only grows. Clients sharing a bottleneck drain
  // together: one's drain gives the others a new least round trip, so their next ones align.
  static constexpr double kProbeRttIntervalS = 5.0;
  static constexpr double kProbeRttS = 0.2;
  // The JPEG qualities of a delta sent lossy while moving, and the one a client starts at.
  // A step down once kQualityVotes lossy deltas in a row left more than kLeftOutForLower of
  // the changed chunks unsent; a step up once as many carried all of it in at most
  // kUsedForHigher of their budget. The votes keep one odd delta from moving it.
  static constexpr int kMovingJpegQualities[] = {35, 50, 65, 80, 90};
  static constexpr size_t kFirstQualityStep = 2;
  static constexpr int kQualityVotes = 3;
  static constexpr double kLeftOutForLower = 0.25;
  static constexpr double kUsedForHigher = 0.5;

  explicit DeliveryPolicy(uint32_t max_in_flight) : max_in_flight_(max_in_flight) {}

  // Whether a delta may be sent now.
  bool may_send(double now_s);
  // Whether the link is what holds the stream back: a round trip in the last kBusyHoldS was
  // over the least by more than kBusyRttExcess (a queue, or deltas that take that long to
  // serialize). The hold keeps the small deltas JPEG makes from reading as an idle link.
  bool link_busy(double now_s) const { return now_s < busy_until_s_; }
  static constexpr double kBusyRttExcess = kDeltaInterval / 2;
  static constexpr double kBusyHoldS = 0.5;
  // The most bytes the next delta should take (its tiles are chosen to fit).
  size_t delta_budget_bytes(double now_s);
  size_t window_bytes(double now_s);

  void sent(uint32_t seq, size_t bytes, double now_s, bool app_limited) {
    link_.sent(seq, bytes, now_s, app_limited);
  }
  void acked(uint32_t seq, double now_s);

  // The JPEG quality for the next delta sent lossy while moving, and what one such delta did:
  // chunks_sent of chunks_changed, in bytes of budget_bytes.
  int moving_jpeg_quality() const { return kMovingJpegQualities[quality_step_]; }
  void lossy_sent(size_t chunks_sent, size_t chunks_changed, size_t bytes, size_t budget_bytes);

  // The estimates, for the client's stats message and /metrics.
  nlohmann::json report(double now_s);
  LinkEstimator& link() { return link_; }

 private:
  // Whether the window is held at one delta to measure the round trip afresh (and until when).
  bool probing_rtt(double now_s);

  uint32_t max_in_flight_;
  LinkEstimator link_;
  std::optional<double> probe_rtt_until_;
  double probe_rtt_started_ = 0.0;
  double busy_until_s_ = -1e300;
  double calm_until_s_ = -1e300;  // round trips until then do not mark the link busy
  size_t quality_step_ = kFirstQualityStep;
  int quality_votes_ = 0;  // > 0: deltas in a row that asked for higher, < 0: for lower
};

}  // namespace frameless::net
