#pragma once
// Inside the service (server.h): the state one Server shares with its connections and its
// listener, on its one network thread. Beast is included here and only by net/'s server files:
// it is slow to compile.

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>

#include <chrono>
#include <optional>
#include <set>

#include "net/connection_slots.h"
#include "net/metrics.h"
#include "net/server.h"
#include "net/static_files.h"
#include "net/still_renderer.h"
#include "net/view_builder.h"
#include "util/log.h"

namespace frameless::net {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;

// Stills waiting behind the one rendering, server-wide (each client has at most one).
constexpr size_t kMaxWaitingStills = 4;

// Expected ends of a connection, not worth a log line.
inline bool expected_end(const beast::error_code& ec) {
  return ec == asio::error::operation_aborted || ec == websocket::error::closed || ec == asio::error::eof ||
         ec == asio::error::connection_reset || ec == beast::error::timeout || ec == http::error::end_of_stream ||
         ec == asio::error::broken_pipe || ec == asio::error::bad_descriptor || ec == asio::error::not_connected;
}

struct Server::Impl {
  Impl(engine::Engine& e, std::optional<SceneCatalog> s, ServerOptions o)
      : engine(e),
        options(std::move(o)),
        files(StaticFiles::load(options.web_root, options.vendor_root)),
        slots(options.limits.max_connections, options.limits.max_connections_per_address),
        builder(engine, [this](std::function<void()> f) { asio::post(io, std::move(f)); }),
        stills([this](std::function<void()> f) { asio::post(io, std::move(f)); }, kMaxWaitingStills),
        budget(options.limits.max_view_memory_bytes) {
    for (const std::string& problem : files.problems()) log::warning("not serving {}", problem);
    if (s) serve(std::move(*s));
  }

  // On the network thread (or before it runs): from now on the scenes are served.
  void serve(SceneCatalog s) {
    scenes.emplace(std::move(s));
    sessions.emplace(SessionContext{engine, *scenes, builder, budget, options.defaults}, options.limits.max_sessions);
  }
  bool loading() const { return !sessions; }

  class Connection;
  class HttpConnection;

  engine::Engine& engine;
  ServerOptions options;
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::signal_set signals{io, SIGINT, SIGTERM};
  asio::steady_timer accept_backoff{io};
  std::chrono::milliseconds accept_delay{0};
  std::chrono::steady_clock::time_point accept_logged{};
  uint64_t accept_errors_since_log = 0;
  StaticFiles files;
  ConnectionSlots slots;
  // Declared before the sessions (which retire their Views through it) and after io (which it
  // posts built Views to).
  ViewBuilder builder;
  StillRenderer stills;
  ViewMemoryBudget budget;
  std::optional<SceneCatalog> scenes;  // empty while they load
  std::optional<SessionRegistry> sessions;  // made with the scenes
  Metrics metrics;
  std::set<std::shared_ptr<Connection>> connections;
  std::set<HttpConnection*> http_connections;  // owned by their handlers; listed to be aborted
  bool stopping = false;
  std::chrono::steady_clock::time_point stop_started;

  void accept();
  void on_accept_error(const beast::error_code& ec);
  void refuse_connection(tcp::socket& socket, const std::string& why);
  void shutdown();
  http::response<http::string_body> respond(const http::request<http::string_body>& req);
  std::string metrics_text();
};

}  // namespace frameless::net
