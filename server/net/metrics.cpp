#include "net/metrics.h"

#include <fmt/format.h>

namespace frameless::net {

std::string Metrics::prometheus_text(uint64_t render_pixels, uint64_t render_rays) const {
  std::string out;
  auto metric = [&](const char* name, const char* type, const char* help, uint64_t value) {
    out += fmt::format("# HELP {} {}\n# TYPE {} {}\n{} {}\n", name, help, name, type, name, value);
  };
  metric("frameless_pixels_updated_total", "counter", "Pixel updates by the render threads.", render_pixels);
  metric("frameless_rays_traced_total", "counter", "Rays traced by the render threads.", render_rays);
  metric("frameless_deltas_sent_total", "counter", "Deltas sent to clients.", deltas_sent);
  metric("frameless_delta_bytes_sent_total", "counter", "Bytes of deltas sent to clients.", delta_bytes_sent);
  metric("frameless_delta_pixels_sent_total", "counter", "Pixels carried by deltas.", pixels_sent);
  metric("frameless_coalesced_chunk_updates_total", "counter",
         "Chunk updates merged into a later delta instead of sent one by one.", coalesced_chunk_updates);
  metric("frameless_camera_updates_total", "counter", "Camera messages accepted.", camera_updates);
  metric("frameless_connections_total", "counter", "WebSocket connections accepted.", connections_total);
  metric("frameless_protocol_errors_total", "counter", "Client messages refused.", protocol_errors);
  metric("frameless_clients_connected", "gauge", "Clients connected now.", clients_connected);
  metric("frameless_sessions_active", "gauge", "Sessions (Views) now.", sessions_active);
  out += "# HELP frameless_encoded_bytes_sent_total Delta bytes by encoding.\n";
  out += "# TYPE frameless_encoded_bytes_sent_total counter\n";
  for (Encoding e : kEncodings)
    out += fmt::format("frameless_encoded_bytes_sent_total{{encoding=\"{}\"}} {}\n", to_string(e),
                       bytes_by_encoding[size_t(e)]);
  return out;
}

}  // namespace frameless::net
