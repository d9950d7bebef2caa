#include "net/metrics.h"

#include <fmt/format.h>

#include "embree/isa.h"
#include "embree/packet_width.h"

namespace frameless::net {
namespace {

// A Prometheus label value: backslash, quote and newline escaped.
std::string label_value(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\\' || c == '"') out += '\\';
    if (c == '\n') {
      out += "\\n";
      continue;
    }
    out += c;
  }
  return out;
}

}  // namespace

std::string Metrics::prometheus_text(const Live& live) const {
  std::string out;
  auto metric = [&](const char* name, const char* type, const char* help, uint64_t value) {
    out += fmt::format("# HELP {} {}\n# TYPE {} {}\n{} {}\n", name, help, name, type, name, value);
  };
  metric("frameless_pixels_updated_total", "counter", "Pixel updates by the render threads.", live.render_pixels);
  metric("frameless_rays_traced_total", "counter", "Rays traced by the render threads.", live.render_rays);
  metric("frameless_deltas_sent_total", "counter", "Deltas sent to clients.", deltas_sent);
  metric("frameless_delta_bytes_sent_total", "counter", "Bytes of deltas sent to clients.", delta_bytes_sent);
  metric("frameless_delta_pixels_sent_total", "counter", "Pixels carried by deltas.", pixels_sent);
  metric("frameless_coalesced_chunk_updates_total", "counter",
         "Chunk updates merged into a later delta instead of sent one by one.", coalesced_chunk_updates);
  metric("frameless_camera_updates_total", "counter", "Camera messages accepted.", camera_updates);
  metric("frameless_connections_total", "counter", "WebSocket connections accepted.", connections_total);
  metric("frameless_protocol_errors_total", "counter", "Client messages refused.", protocol_errors);
  metric("frameless_clients_connected", "gauge", "Clients connected now.", clients_connected);
  metric("frameless_sessions_active", "gauge", "Sessions now.", sessions_active);
  metric("frameless_views_active", "gauge", "Views the render threads hold now.", live.views);
  metric("frameless_render_threads", "gauge", "Render threads.", live.render_threads);
  metric("frameless_render_threads_resting", "gauge",
         "Render threads asleep because every View they render has converged.", live.render_threads_resting);
  metric("frameless_view_memory_bytes", "gauge", "View memory reserved by sessions (--max-view-memory).",
         live.view_memory_bytes);
  metric("frameless_connections_open", "gauge", "TCP connections open now (HTTP and WebSocket).",
         live.connections_open);
  metric("frameless_loading", "gauge", "1 while the server loads its scenes (/healthz answers 503), then 0.",
         uint64_t(live.loading));
  metric("frameless_http_requests_total", "counter", "HTTP requests answered.", http_requests);
  metric("frameless_handshakes_refused_total", "counter", "WebSocket upgrades refused (path, query, Origin, token).",
         handshakes_refused);
  metric("frameless_sessions_refused_total", "counter", "Hellos refused for --max-sessions or --max-view-memory.",
         sessions_refused);
  metric("frameless_resizes_refused_total", "counter", "Resolution changes refused for --max-view-memory.",
         resizes_refused);
  metric("frameless_clients_rate_limited_total", "counter", "Clients closed for --max-messages-per-second.",
         clients_rate_limited);
  metric("frameless_accept_errors_total", "counter", "Failed accepts (the listener backs off after each).",
         accept_errors);
  metric("frameless_scene_switches_total", "counter", "Scene messages (switches asked for).", scene_switches);
  metric("frameless_stills_rendered_total", "counter", "Stills rendered and sent.", stills_rendered);
  metric("frameless_stills_refused_total", "counter", "Still requests refused (busy, queue full, too large).",
         stills_refused);
  out += "# HELP frameless_connections_refused_total Connections refused at accept, by limit.\n";
  out += "# TYPE frameless_connections_refused_total counter\n";
  out += fmt::format("frameless_connections_refused_total{{limit=\"total\"}} {}\n", connections_refused_total_limit);
  out += fmt::format("frameless_connections_refused_total{{limit=\"per_address\"}} {}\n", connections_refused_address_limit);
  out += "# HELP frameless_encoded_bytes_sent_total Delta bytes by encoding.\n";
  out += "# TYPE frameless_encoded_bytes_sent_total counter\n";
  for (Encoding e : kEncodings)
    out += fmt::format("frameless_encoded_bytes_sent_total{{encoding=\"{}\"}} {}\n", to_string(e),
                       bytes_by_encoding[size_t(e)]);
  // What the figures above were measured on, as Prometheus "info" metrics are written.
  out += "# HELP frameless_machine_info The CPU, Embree's ISA in use and the rays per Embree packet.\n";
  out += "# TYPE frameless_machine_info gauge\n";
  out += fmt::format("frameless_machine_info{{cpu=\"{}\",isa=\"{}\",cpu_isa=\"{}\",packet_width=\"{}\"}} 1\n",
                     label_value(embree::cpu_model()), embree::to_string(embree::isa_in_use()),
                     embree::to_string(embree::cpu_isa()), embree::packet_width());
  return out;
}

}  // namespace frameless::net
