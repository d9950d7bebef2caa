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
  std::array<uint64_t, kEncodingCount> bytes_by_encoding{};  // indexed by Encoding
  uint64_t pixels_sent = 0;
  uint64_t coalesced_chunk_updates = 0;
  uint64_t camera_updates = 0;
  uint64_t connections_total = 0;
  uint64_t clients_connected = 0;
  uint64_t protocol_errors = 0;
  uint64_t sessions_active = 0;
  uint64_t http_requests = 0;
  uint64_t connections_refused_total_limit = 0;      // --max-connections
  uint64_t connections_refused_address_limit = 0;    // --max-connections-per-address
  uint64_t handshakes_refused = 0;                   // bad path or query, Origin, token
  uint64_t sessions_refused = 0;                     // --max-sessions, --max-view-memory
  uint64_t resizes_refused = 0;                      // --max-view-memory
  uint64_t clients_rate_limited = 0;                 // --max-messages-per-second
  uint64_t accept_errors = 0;
  uint64_t scene_switches = 0;   // scene messages, refused ones included
  uint64_t stills_rendered = 0;
  uint64_t stills_refused = 0;   // a still in progress already, the queue full, too many samples

  // Figures read when the page is made rather than counted here.
  struct Live {
    uint64_t render_pixels = 0;  // pixel updates of every View since the server started
    uint64_t render_rays = 0;
    uint64_t views = 0;          // Views the engine renders now
    uint64_t render_threads = 0;
    uint64_t render_threads_resting = 0;  // asleep: every View they render has converged
    uint64_t view_memory_bytes = 0;  // reserved by sessions against --max-view-memory
    uint64_t connections_open = 0;   // TCP connections, HTTP and WebSocket
    bool loading = false;            // the scenes are still loading: nothing is served yet
  };
  std::string prometheus_text(const Live& live) const;
};

}  // namespace frameless::net
