#include "net/http_connection.h"

#include <fmt/format.h>

#include <string>
#include <string_view>

#include "net/protocol.h"
#include "net/websocket_connection.h"

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

// HTTP: a request must arrive within this time; requests per connection are rate limited.
constexpr auto kHttpRequestTimeout = 30s;
constexpr double kHttpRequestsPerSecond = 50, kHttpRequestBurst = 100;

std::string_view sv(beast::string_view s) { return {s.data(), s.size()}; }

std::string query_of(std::string_view target) {
  auto q = target.find('?');
  return q == std::string_view::npos ? "" : std::string(target.substr(q + 1));
}

std::string path_of(std::string_view target) { return std::string(target.substr(0, target.find('?'))); }

}  // namespace

std::string Server::Impl::metrics_text() {
  Metrics::Live live;
  live.loading = loading();
  live.render_pixels = sessions ? sessions->rendered_pixels() : 0;
  live.render_rays = sessions ? sessions->rendered_rays() : 0;
  live.views = engine.view_count();
  live.render_threads = uint64_t(engine.threads());
  live.render_threads_resting = uint64_t(engine.resting_threads());
  live.view_memory_bytes = budget.used();
  live.connections_open = slots.open();
  std::string text = metrics.prometheus_text(live);
  if (options.extra_metrics) text += options.extra_metrics();
  return text;
}

http::response<http::string_body> Server::Impl::respond(const http::request<http::string_body>& req) {
  ++metrics.http_requests;
  const bool head = req.method() == http::verb::head;
  auto reply = [&](http::status status, std::string body, const char* type) {
    http::response<http::string_body> res{status, req.version()};
    res.set(http::field::server, "frameless");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-cache");
    res.set("X-Content-Type-Options", "nosniff");
    res.keep_alive(req.keep_alive());
    res.content_length(body.size());
    if (!head) res.body() = std::move(body);
    return res;
  };
  if (req.method() != http::verb::get && !head) {
    auto res = reply(http::status::method_not_allowed, "GET and HEAD only\n", "text/plain");
    res.set(http::field::allow, "GET, HEAD");
    return res;
  }
  const std::string path = path_of(sv(req.target()));
  if (path == "/healthz") {
    if (!loading()) return reply(http::status::ok, "ok\n", "text/plain");
    auto res = reply(http::status::service_unavailable, "loading\n", "text/plain");
    res.set(http::field::retry_after, "2");
    return res;
  }
  if (path == "/favicon.ico") return reply(http::status::no_content, "", "image/x-icon");
  if (path == "/metrics") {
    // With a token, the figures are the token holder's: Authorization: Bearer, or ?token=.
    std::string given;
    std::string_view auth = sv(req[http::field::authorization]);
    if (auth.rfind("Bearer ", 0) == 0) given = std::string(auth.substr(7));
    else if (auto q = parse_websocket_query(query_of(sv(req.target()))); auto* wq = std::get_if<WebSocketQuery>(&q))
      given = wq->token.value_or("");
    if (options.access.token_required() && !options.access.token_matches(given)) {
      auto res = reply(http::status::unauthorized, "a token is needed\n", "text/plain");
      res.set(http::field::www_authenticate, "Bearer");
      return res;
    }
    return reply(http::status::ok, metrics_text(), "text/plain; version=0.0.4");
  }
  if (path == "/ws") return reply(http::status::bad_request, "a WebSocket upgrade is needed\n", "text/plain");
  // Everything else is one of the listed files or nothing: the path is looked up, never opened.
  if (const StaticFile* file = files.find(path)) {
    auto res = reply(http::status::ok, file->body, file->content_type.c_str());
    if (path == "/" || path == "/index.html")
      res.set("Content-Security-Policy",
              "default-src 'self'; connect-src 'self' ws: wss:; script-src 'self' 'unsafe-inline'; img-src 'self' blob: data:");
    return res;
  }
  return reply(http::status::not_found, "not found\n", "text/plain");
}
Server::Impl::HttpConnection::HttpConnection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot)
    : server_(server), stream_(std::move(socket)), slot_(std::move(slot)),
      rate_(kHttpRequestsPerSecond, kHttpRequestBurst) {
  server_.http_connections.insert(this);
}

Server::Impl::HttpConnection::~HttpConnection() { server_.http_connections.erase(this); }

void Server::Impl::HttpConnection::abort() {
  beast::error_code ignored;
  stream_.socket().close(ignored);
}

void Server::Impl::HttpConnection::read() {
  parser_.emplace();
  parser_->header_limit(16 * 1024);
  parser_->body_limit(16 * 1024);
  stream_.expires_after(kHttpRequestTimeout);
  http::async_read(stream_, buffer_, *parser_,
                   [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
}

void Server::Impl::HttpConnection::on_read(beast::error_code ec) {
  if (ec) {
    if (!expected_end(ec)) log::debug("http: {}", ec.message());
    return;
  }
  http::request<http::string_body> req = parser_->release();
  if (websocket::is_upgrade(req)) return upgrade(std::move(req));
  std::shared_ptr<http::response<http::string_body>> res;
  if (server_.stopping || !rate_.allow(std::chrono::steady_clock::now())) {
    res = refusal(req, server_.stopping ? http::status::service_unavailable : http::status::too_many_requests,
                  server_.stopping ? "the server is shutting down\n" : "too many requests\n");
  } else {
    res = std::make_shared<http::response<http::string_body>>(server_.respond(req));
  }
  http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, size_t) {
    if (!ec && res->keep_alive()) return self->read();
    beast::error_code ignored;
    self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  });
}

std::shared_ptr<http::response<http::string_body>> Server::Impl::HttpConnection::refusal(const http::request<http::string_body>& req,
                                                                  http::status status, std::string body) {
  auto res = std::make_shared<http::response<http::string_body>>(status, req.version());
  res->set(http::field::server, "frameless");
  res->set(http::field::content_type, "text/plain");
  if (status == http::status::unauthorized) res->set(http::field::www_authenticate, "Bearer");
  res->body() = std::move(body);
  res->prepare_payload();
  res->keep_alive(false);
  return res;
}

void Server::Impl::HttpConnection::refuse(const http::request<http::string_body>& req, http::status status, std::string body) {
  ++server_.metrics.handshakes_refused;
  auto res = refusal(req, status, std::move(body));
  http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {
    beast::error_code ignored;
    self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  });
}

void Server::Impl::HttpConnection::upgrade(http::request<http::string_body> req) {
  if (path_of(sv(req.target())) != "/ws")
    return refuse(req, http::status::not_found, "the WebSocket endpoint is /ws\n");
  auto query = parse_websocket_query(query_of(sv(req.target())));
  if (auto* problem = std::get_if<std::string>(&query))
    return refuse(req, http::status::bad_request, "/ws: " + *problem + "\n");
  if (server_.stopping) return refuse(req, http::status::service_unavailable, "the server is shutting down\n");
  if (!server_.options.access.origin_allowed(sv(req[http::field::origin]), sv(req[http::field::host])))
    return refuse(req, http::status::forbidden, "this Origin may not connect (frameless serve --allow-origin)\n");
  WebSocketQuery& q = std::get<WebSocketQuery>(query);
  if (q.token && !server_.options.access.token_matches(*q.token))
    return refuse(req, http::status::unauthorized, "wrong token\n");
  auto connection = std::make_shared<Connection>(server_, stream_.release_socket(), std::move(slot_), std::move(q));
  server_.connections.insert(connection);
  connection->start(std::move(req));
}

}  // namespace frameless::net
