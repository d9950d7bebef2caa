#include "net/delivery_policy.h"

#include <algorithm>
#include <cmath>

namespace frameless::net {

size_t DeliveryPolicy::window_bytes(double now_s) {
  const std::optional<double> bdp = link_.bdp_bytes(now_s);
  if (!bdp) return kInitialWindowBytes;
  const double gain = link_.pipe_full() ? kSteadyGain : kStartupGain;
  const double window = gain * *bdp + double(delta_budget_bytes(now_s));
  return size_t(std::min(window, 1e12));
}

size_t DeliveryPolicy::delta_budget_bytes(double now_s) {
  const std::optional<double> rate = link_.rate_bytes_per_s(now_s);
  if (!rate) return kInitialWindowBytes / 2;
  return size_t(std::clamp(*rate * kDeltaInterval, double(kMinDeltaBytes), 1e12));
}

bool DeliveryPolicy::may_send(double now_s) {
  const size_t deltas = link_.in_flight_deltas();
  if (deltas >= max_in_flight_) return false;
  if (deltas < kAlwaysInFlight) return true;
  return link_.in_flight_bytes() + delta_budget_bytes(now_s) <= window_bytes(now_s);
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
          {"probing", !link_.pipe_full()}};
}

}  // namespace frameless::net
