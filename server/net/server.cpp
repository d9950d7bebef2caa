#include "net/server.h"

#include <fmt/format.h>

#include <chrono>
#include <functional>
#include <set>

#include "net/http_connection.h"
#include "net/server_impl.h"
#include "net/websocket_connection.h"
#include "util/user_error.h"

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

// Shutdown waits at most this long for every connection to finish.
constexpr auto kShutdownDeadline = 1s;

}  // namespace

bool is_loopback_bind(const std::string& bind) {
  beast::error_code ec;
  auto address = asio::ip::make_address(bind, ec);
  return !ec && address.is_loopback();
}

Server::Server(engine::Engine& engine, SceneCatalog scenes, ServerOptions options)
    : impl_(std::make_unique<Impl>(engine, std::move(scenes), std::move(options))) {}

Server::Server(engine::Engine& engine, ServerOptions options)
    : impl_(std::make_unique<Impl>(engine, std::nullopt, std::move(options))) {}

void Server::serve_scenes(SceneCatalog scenes, SessionDefaults defaults) {
  auto shared = std::make_shared<SceneCatalog>(std::move(scenes));
  asio::post(impl_->io, [this, shared, defaults] {
    if (impl_->stopping) return;
    impl_->options.defaults = defaults;
    impl_->serve(std::move(*shared));
  });
}

Server::~Server() = default;

uint16_t Server::listen() {
  beast::error_code ec;
  auto address = asio::ip::make_address(impl_->options.bind, ec);
  if (ec) throw UserError(fmt::format("--bind {}: not an IP address", impl_->options.bind));
  impl_->options.access.loopback_only = address.is_loopback();
  tcp::endpoint endpoint(address, impl_->options.port);
  tcp::acceptor& a = impl_->acceptor;
  a.open(endpoint.protocol(), ec);
  if (!ec) a.set_option(asio::socket_base::reuse_address(true), ec);
  if (!ec) a.bind(endpoint, ec);
  if (!ec) a.listen(asio::socket_base::max_listen_connections, ec);
  if (ec) throw UserError(fmt::format("cannot listen on {}:{}: {}", impl_->options.bind, impl_->options.port, ec.message()));
  return a.local_endpoint().port();
}

void Server::run() {
  impl_->signals.async_wait([this](beast::error_code ec, int) {
    if (!ec) impl_->shutdown();
  });
  impl_->accept();
  // A load that takes a while says where the server already answers (with "loading").
  asio::steady_timer loading_notice(impl_->io);
  loading_notice.expires_after(1s);
  loading_notice.async_wait([this](beast::error_code ec) {
    if (ec || !impl_->loading() || impl_->stopping) return;
    beast::error_code local_ec;
    const tcp::endpoint at = impl_->acceptor.local_endpoint(local_ec);
    if (local_ec) return;
    const std::string host = at.address().is_v6() ? "[" + at.address().to_string() + "]" : at.address().to_string();
    log::info("listening on http://{}:{}/ while the scenes load (/healthz answers 503 until they are served)", host,
              at.port());
  });
  // Closing handshakes get a moment; then whatever is left is dropped.
  asio::steady_timer deadline(impl_->io);
  std::function<void()> watch = [&] {
    deadline.expires_after(50ms);
    deadline.async_wait([&](beast::error_code) {
      if (!impl_->stopping) return watch();
      if (impl_->connections.empty() || std::chrono::steady_clock::now() - impl_->stop_started > kShutdownDeadline)
        return impl_->io.stop();
      watch();
    });
  };
  watch();
  impl_->io.run();
  // What is left is dropped: its sockets closed, its handlers run to the end, so every
  // connection leaves its session and gives back its slot while all it refers to still exists.
  for (const auto& c : std::set<std::shared_ptr<Impl::Connection>>(impl_->connections)) c->abort();
  for (Impl::HttpConnection* h : std::set<Impl::HttpConnection*>(impl_->http_connections)) h->abort();
  impl_->io.restart();
  impl_->io.run_for(2s);
}

void Server::stop() {
  asio::post(impl_->io, [this] { impl_->shutdown(); });
}

}  // namespace frameless::net
