#pragma once
// The service: one port for HTTP (the browser client's files, /healthz, /metrics) and the
// WebSocket /ws, on Boost.Beast with one network thread. Network code never renders; it reads
// Views through their lock-free display words and chunk versions, and has Views built and
// retired on a thread of their own (ViewBuilder).

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "engine/engine.h"
#include "net/access_policy.h"
#include "net/service_limits.h"
#include "net/session.h"

namespace frameless::net {

struct ServerOptions {
  std::string bind = "127.0.0.1";
  uint16_t port = 8080;  // 0: any free port
  std::string web_root;  // the browser client's folder (client/web)
  std::string vendor_root;  // node_modules, for the client's third-party modules
  SessionDefaults defaults;
  ServiceLimits limits;
  AccessPolicy access;  // its loopback_only is set from `bind` by listen()
  // More Prometheus text for /metrics (an MPI job's front: its link to the other ranks); any thread.
  std::function<std::string()> extra_metrics;
};

class Server {
 public:
  // New sessions start with the catalog's first scene; clients switch among its scenes by name.
  Server(engine::Engine& engine, SceneCatalog scenes, ServerOptions options);
  // A server whose scenes are still loading: it answers /healthz with 503 and the page's files,
  // and closes WebSocket clients after their hello with 1013 (try again later), until
  // serve_scenes() gives it its scenes.
  Server(engine::Engine& engine, ServerOptions options);
  // Any thread: the scenes, and the session defaults that follow from them (the first scene's
  // size); from now on the server serves them.
  void serve_scenes(SceneCatalog scenes, SessionDefaults defaults);
  ~Server();

  // Binds and listens; throws UserError when the address cannot be used. Returns the port.
  uint16_t listen();
  // Serves until SIGINT or SIGTERM (or stop()), then closes every client with 1001 and returns.
  void run();
  // Any thread: begin the same clean shutdown a signal starts.
  void stop();

  struct Impl;  // Beast lives in server.cpp alone: it is slow to compile

 private:
  std::unique_ptr<Impl> impl_;
};

// True when every address `bind` can stand for is loopback (127.0.0.0/8, ::1).
bool is_loopback_bind(const std::string& bind);

}  // namespace frameless::net
