#pragma once
// What one client, one address and all clients together may take of the service. Each limit has
// a name, a default, a command-line option of `frameless serve` and its own refusal, all listed
// in proto/PROTOCOL.md ("Limits") and README.md.

#include <cstddef>
#include <cstdint>

namespace frameless::net {

struct ServiceLimits {
  // TCP connections open at once (HTTP and WebSocket); past it a new one gets HTTP 503.
  size_t max_connections = 512;
  // The same, from one client address.
  size_t max_connections_per_address = 32;
  // Sessions (Views) at once; a hello that would make one more is closed with 1013.
  size_t max_sessions = 32;
  // Memory of all sessions' Views together, counted before a View is built; a new session past
  // it is closed with 1013, a resize past it gets an error reply and keeps the old size.
  size_t max_view_memory_bytes = size_t(4) << 30;
  // Messages a client may send per second, sustained, and in one burst; past it, close 1008.
  double max_messages_per_second = 500;
  double max_message_burst = 1000;
  // A WebSocket client must say hello within this many seconds, or is closed with 1008.
  double hello_timeout_seconds = 10;
};

}  // namespace frameless::net
