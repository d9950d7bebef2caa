#pragma once
// The service's counters, rendered in the Prometheus text format for GET /metrics. Updated and
// read on the network thread only (render figures come from the Views' own atomic counters).

#include <array>
#include <cstdint>
#include <string>

#include "net/delta.h"

namespace frameless::net {

struct Metrics {
  uint64_t deltas_sent = 0;
  uint64_t delta_bytes_sent = 0;
  std::array<uint64_t, 3> bytes_by_encoding{};  // indexed by Encoding
  uint64_t pixels_sent = 0;
  uint64_t coalesced_chunk_updates = 0;
  uint64_t camera_updates = 0;
  uint64_t connections_total = 0;
  uint64_t clients_connected = 0;
  uint64_t protocol_errors = 0;
  uint64_t sessions_active = 0;

  // render_pixels: pixel updates of every View since the server started.
  std::string prometheus_text(uint64_t render_pixels, uint64_t render_rays) const;
};

}  // namespace frameless::net
