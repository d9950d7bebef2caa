// The listener: accepting connections within the slots' limits, backing off after accept
// errors, and the clean shutdown that closes every client.

#include <fmt/format.h>

#include "net/http_connection.h"
#include "net/server_impl.h"
#include "net/websocket_connection.h"

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

// Listener back-off after an accept error (EMFILE and the like): doubling from the first to the
// last, so a full descriptor table costs a few wake-ups a second, not a spin.
constexpr auto kAcceptBackoffFirst = 10ms;
constexpr auto kAcceptBackoffMax = 1000ms;
constexpr auto kAcceptLogInterval = 10s;

}  // namespace

void Server::Impl::refuse_connection(tcp::socket& socket, const std::string& why) {
  // Best effort and never blocking: the refusal fits any socket buffer, and a peer that has sent
  // nothing yet reads it before the close.
  std::string body = why + "\n";
  std::string response = fmt::format(
      "HTTP/1.1 503 Service Unavailable\r\nServer: frameless\r\nContent-Type: text/plain\r\nContent-Length: {}\r\n"
      "Retry-After: 5\r\nConnection: close\r\n\r\n{}",
      body.size(), body);
  beast::error_code ignored;
  socket.non_blocking(true, ignored);
  socket.write_some(asio::buffer(response), ignored);
  socket.shutdown(tcp::socket::shutdown_both, ignored);
  socket.close(ignored);
}

void Server::Impl::on_accept_error(const beast::error_code& ec) {
  ++metrics.accept_errors;
  ++accept_errors_since_log;
  auto now = std::chrono::steady_clock::now();
  accept_delay = std::min<std::chrono::milliseconds>(
      kAcceptBackoffMax, accept_delay.count() == 0 ? kAcceptBackoffFirst : accept_delay * 2);
  if (now - accept_logged >= kAcceptLogInterval) {
    log::warning("accept: {} ({} failed accepts since the last line; retrying after {} ms)", ec.message(),
                 accept_errors_since_log, accept_delay.count());
    accept_logged = now;
    accept_errors_since_log = 0;
  }
  accept_backoff.expires_after(accept_delay);
  accept_backoff.async_wait([this](beast::error_code ec) {
    if (!ec && acceptor.is_open()) accept();
  });
}

void Server::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (!acceptor.is_open()) return;
    if (ec) {
      if (ec != asio::error::operation_aborted) on_accept_error(ec);
      return;
    }
    accept_delay = std::chrono::milliseconds(0);
    beast::error_code peer_ec;
    std::string address = socket.remote_endpoint(peer_ec).address().to_string();
    ConnectionSlots::Refusal why = ConnectionSlots::Refusal::none;
    ConnectionSlots::Slot slot = slots.take(peer_ec ? "?" : address, &why);
    if (!slot) {
      if (why == ConnectionSlots::Refusal::total) {
        ++metrics.connections_refused_total_limit;
        refuse_connection(socket, fmt::format("the server has {} connections, its limit", slots.max_total()));
      } else {
        ++metrics.connections_refused_address_limit;
        refuse_connection(socket, fmt::format("{} connections from your address, the limit", slots.max_per_address()));
      }
    } else {
      std::make_shared<HttpConnection>(*this, std::move(socket), std::move(slot))->read();
    }
    accept();
  });
}

void Server::Impl::shutdown() {
  if (stopping) return;
  stopping = true;
  stop_started = std::chrono::steady_clock::now();
  // A scene that failed to load stops a server nobody has used: no line then, only the error's.
  if (!loading() || !connections.empty()) log::info("shutting down: closing {} client connections", connections.size());
  beast::error_code ignored;
  acceptor.close(ignored);
  accept_backoff.cancel();
  signals.cancel(ignored);
  for (const auto& c : std::set<std::shared_ptr<Connection>>(connections))
    c->close(websocket::close_code::going_away, "server shutting down");
}
}  // namespace frameless::net
