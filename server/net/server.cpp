#include "net/server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>

#include <chrono>
#include <deque>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>

#include "net/delta_stream.h"
#include "net/metrics.h"
#include "net/protocol.h"
#include "util/log.h"
#include "util/user_error.h"

namespace frameless::net {
namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace asio = boost::asio;
using tcp = asio::ip::tcp;
using namespace std::chrono_literals;

// How often a connection looks for changed tiles when it may send, and the least time between
// two deltas to one client: changes coalesce for at least this long, so a fast client gets at
// most 125 deltas a second (twice a 60 Hz display) instead of a stream of tiny ones, each with its own header (and, for
// JPEG, its own encoder setup), for at most this much added latency.
constexpr auto kPollInterval = 8ms;
constexpr auto kMinDeltaInterval = 8ms;
// Control messages waiting to go out to one client; a client that lets more pile up is dropped.
constexpr size_t kMaxQueuedTexts = 256;

double unix_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

const char* content_type(const std::filesystem::path& p) {
  std::string ext = p.extension().string();
  if (ext == ".html") return "text/html; charset=utf-8";
  if (ext == ".js" || ext == ".mjs") return "text/javascript; charset=utf-8";
  if (ext == ".css") return "text/css; charset=utf-8";
  if (ext == ".json") return "application/json";
  if (ext == ".png") return "image/png";
  if (ext == ".svg") return "image/svg+xml";
  return "application/octet-stream";
}

// Expected ends of a connection, not worth a log line.
bool expected_end(const beast::error_code& ec) {
  return ec == asio::error::operation_aborted || ec == websocket::error::closed || ec == asio::error::eof ||
         ec == asio::error::connection_reset || ec == beast::error::timeout || ec == http::error::end_of_stream ||
         ec == asio::error::broken_pipe;
}

}  // namespace

struct Server::Impl {
  Impl(engine::Engine& e, std::shared_ptr<const Scene> s, ServerOptions o)
      : engine(e), scene(std::move(s)), options(std::move(o)), sessions(engine, scene, options.defaults) {}

  class Connection;

  engine::Engine& engine;
  std::shared_ptr<const Scene> scene;
  ServerOptions options;
  asio::io_context io{1};
  tcp::acceptor acceptor{io};
  asio::signal_set signals{io, SIGINT, SIGTERM};
  SessionRegistry sessions;
  Metrics metrics;
  std::set<std::shared_ptr<Connection>> connections;
  bool stopping = false;
  std::chrono::steady_clock::time_point stop_started;

  void accept();
  void shutdown();
  http::response<http::string_body> respond(const http::request<http::string_body>& req);
  void serve_http(tcp::socket socket);
};

// One client's WebSocket: the read loop, one write in flight at a time, and the delta flow.
class Server::Impl::Connection : public std::enable_shared_from_this<Connection>, public SessionClient {
 public:
  Connection(Impl& server, tcp::socket socket, std::string session_name)
      : server_(server), ws_(std::move(socket)), session_name_(std::move(session_name)), poll_(server.io),
        stats_timer_(server.io) {}

  void start(http::request<http::string_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "frameless"); }));
    ws_.read_message_max(kMaxClientMessageBytes);
    ws_.binary(false);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return self->finish(ec);
      ++self->server_.metrics.connections_total;
      ++self->server_.metrics.clients_connected;
      self->counted_ = true;
      self->read();
    });
  }

  // Shutdown: a close frame, then the read loop ends.
  void close(websocket::close_code code, const std::string& reason) {
    if (closing_) return;
    closing_ = true;
    poll_.cancel();
    stats_timer_.cancel();
    ws_.async_close(websocket::close_reason(code, reason), [self = shared_from_this()](beast::error_code) {});
  }

  void send_json(const nlohmann::json& message) override {
    if (closing_) return;
    if (texts_.size() >= kMaxQueuedTexts) return close(websocket::close_code::policy_error, "not reading messages");
    texts_.push_back(message.dump());
    write();
  }

  void view_replaced() override {
    stream_.reset(*session_->view());
    nlohmann::json hello = session_->hello_json();
    hello["encoding"] = to_string(encoding_);
    send_json(hello);
  }

 private:
  void read() {
    ws_.async_read(buffer_, [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

  void on_read(beast::error_code ec) {
    if (ec) return finish(ec);  // Beast itself closes with 1009 (too big) or 1007 (bad UTF-8)
    if (closing_) return read();
    if (!ws_.got_text()) {
      ++server_.metrics.protocol_errors;
      return close(websocket::close_code::unknown_data, "clients send text frames only");
    }
    std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    handle(text);
    read();
  }

  void handle(const std::string& text) {
    auto parsed = parse_client_message(text);
    if (auto* error = std::get_if<ProtocolError>(&parsed)) {
      ++server_.metrics.protocol_errors;
      if (error->kind == ProtocolError::Kind::invalid_json)
        return close(websocket::close_code::bad_payload, error->message.substr(0, 120));
      if (!session_) return close(websocket::close_code::policy_error, "the first message must be a hello");
      return send_json(error_message(to_string(error->kind), error->message, error->field, error->for_type));
    }
    ClientMessage& message = std::get<ClientMessage>(parsed);
    if (auto* hello = std::get_if<HelloMessage>(&message)) return on_hello(*hello);
    if (!session_) {
      ++server_.metrics.protocol_errors;
      return close(websocket::close_code::policy_error, "the first message must be a hello");
    }
    if (auto* camera = std::get_if<CameraMessage>(&message)) {
      ++server_.metrics.camera_updates;
      uint32_t session_sequence = session_->set_camera(this, *camera);
      stream_.camera_sent(session_sequence, camera->seq, camera->time);
    } else if (auto* settings = std::get_if<SettingsMessage>(&message)) {
      if (settings->encoding) encoding_ = *settings->encoding;
      if (settings->jpeg_quality) jpeg_quality_ = *settings->jpeg_quality;
      session_->apply_settings(*settings);
      nlohmann::json reply = session_->settings_json();
      reply["encoding"] = to_string(encoding_);
      reply["jpeg_quality"] = jpeg_quality_;
      for (SessionClient* c : session_->clients())
        if (c != this) c->send_json(session_->settings_json());
      send_json(reply);
    } else if (auto* ack = std::get_if<AckMessage>(&message)) {
      if (!stream_.ack(ack->seq)) {
        ++server_.metrics.protocol_errors;
        return send_json(error_message("bad_state", fmt::format("ack: delta {} was never sent", ack->seq), "seq", "ack"));
      }
      write();
    }
  }

  void on_hello(const HelloMessage& hello) {
    if (session_) {
      ++server_.metrics.protocol_errors;
      return close(websocket::close_code::policy_error, "a second hello");
    }
    if (hello.version != kProtocolVersion) {
      ++server_.metrics.protocol_errors;
      return close(websocket::close_code::policy_error, fmt::format("unsupported version {}", hello.version));
    }
    if (hello.encoding) encoding_ = *hello.encoding;
    session_ = server_.sessions.join(session_name_, this);
    server_.metrics.sessions_active = server_.sessions.size();
    stream_.reset(*session_->view());
    nlohmann::json reply = session_->hello_json();
    reply["encoding"] = to_string(encoding_);
    send_json(reply);
    poll();
    send_stats();
  }

  void poll() {
    poll_.expires_after(kPollInterval);
    poll_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closing_) return;
      self->write();
      self->poll();
    });
  }

  void send_stats() {
    stats_timer_.expires_after(1s);
    stats_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closing_) return;
      uint64_t pixels = self->session_->rendered_pixels();
      self->send_json({{"type", "stats"},
                       {"session_clients", self->session_->clients().size()},
                       {"render_pixels_per_s", pixels - self->last_pixels_},
                       {"deltas_sent", self->deltas_sent_},
                       {"bytes_sent", self->bytes_sent_},
                       {"camera_seq", self->session_->view()->camera().sequence}});
      self->last_pixels_ = pixels;
      self->send_stats();
    });
  }

  // Starts the next write if none is in flight: queued control messages first, then a delta
  // when the client has room for one and something changed.
  void write() {
    if (writing_ || closing_) return;
    if (!texts_.empty()) {
      writing_ = true;
      outgoing_text_ = std::move(texts_.front());
      texts_.pop_front();
      ws_.text(true);
      ws_.async_write(asio::buffer(outgoing_text_), [self = shared_from_this()](beast::error_code ec, size_t) {
        self->on_write(ec);
      });
      return;
    }
    if (!session_) return;
    auto now = std::chrono::steady_clock::now();
    if (now - last_delta_time_ < kMinDeltaInterval) return;  // the poll timer comes back
    DeltaStats stats;
    if (!stream_.can_send()) return;
    auto delta = stream_.next(*session_->view(), session_->snapshot(), encoding_, jpeg_quality_, unix_ms(), &stats,
                              &session_->tile_cache(), &session_->shared_deltas());
    if (!delta) return;
    writing_ = true;
    last_delta_time_ = now;
    outgoing_delta_ = std::move(*delta);
    Metrics& m = server_.metrics;
    ++m.deltas_sent;
    m.delta_bytes_sent += outgoing_delta_.size();
    m.bytes_by_encoding[size_t(encoding_)] += outgoing_delta_.size();
    m.pixels_sent += stats.pixels;
    m.coalesced_chunk_updates += stats.coalesced_updates;
    ++deltas_sent_;
    bytes_sent_ += outgoing_delta_.size();
    ws_.binary(true);
    ws_.async_write(asio::buffer(outgoing_delta_), [self = shared_from_this()](beast::error_code ec, size_t) {
      self->on_write(ec);
    });
  }

  void on_write(beast::error_code ec) {
    writing_ = false;
    if (ec) return finish(ec);
    write();
  }

  // The connection is over (closed, failed, or the peer went away): leave the session once.
  void finish(beast::error_code ec) {
    if (finished_) return;
    finished_ = true;
    closing_ = true;
    poll_.cancel();
    stats_timer_.cancel();
    if (ec && !expected_end(ec)) log::warning("client connection: {}", ec.message());
    if (session_) {
      server_.sessions.leave(session_, this);
      server_.metrics.sessions_active = server_.sessions.size();
      session_.reset();
    }
    if (counted_) --server_.metrics.clients_connected;
    server_.connections.erase(shared_from_this());
  }

  Impl& server_;
  websocket::stream<beast::tcp_stream> ws_;
  std::string session_name_;
  beast::flat_buffer buffer_;
  asio::steady_timer poll_, stats_timer_;
  std::shared_ptr<Session> session_;
  DeltaStream stream_;
  Encoding encoding_ = Encoding::raw;
  int jpeg_quality_ = 80;
  std::deque<std::string> texts_;
  std::string outgoing_text_;
  std::vector<uint8_t> outgoing_delta_;
  bool writing_ = false, closing_ = false, finished_ = false, counted_ = false;
  uint64_t deltas_sent_ = 0, bytes_sent_ = 0, last_pixels_ = 0;
  std::chrono::steady_clock::time_point last_delta_time_{};
};

http::response<http::string_body> Server::Impl::respond(const http::request<http::string_body>& req) {
  auto reply = [&](http::status status, std::string body, const char* type) {
    http::response<http::string_body> res{status, req.version()};
    res.set(http::field::server, "frameless");
    res.set(http::field::content_type, type);
    res.set(http::field::cache_control, "no-cache");
    res.keep_alive(req.keep_alive());
    res.body() = std::move(body);
    res.prepare_payload();
    return res;
  };
  if (req.method() != http::verb::get) {
    auto res = reply(http::status::method_not_allowed, "GET only\n", "text/plain");
    res.set(http::field::allow, "GET");
    return res;
  }
  std::string target(req.target());
  if (auto q = target.find('?'); q != std::string::npos) target.resize(q);
  if (target == "/healthz") return reply(http::status::ok, "ok\n", "text/plain");
  if (target == "/favicon.ico") return reply(http::status::no_content, "", "image/x-icon");
  if (target == "/metrics")
    return reply(http::status::ok, metrics.prometheus_text(sessions.rendered_pixels(), sessions.rendered_rays()),
                 "text/plain; version=0.0.4");
  if (target == "/ws") return reply(http::status::bad_request, "a WebSocket upgrade is needed\n", "text/plain");

  // Static files: the browser client, and its third-party modules under /vendor/.
  std::filesystem::path root = options.web_root, relative;
  if (target.rfind("/vendor/", 0) == 0) {
    root = options.vendor_root;
    relative = target.substr(8);
  } else {
    relative = target == "/" ? "index.html" : target.substr(1);
  }
  for (const auto& part : relative)
    if (part == ".." || part.string().find('\\') != std::string::npos)
      return reply(http::status::bad_request, "bad path\n", "text/plain");
  std::filesystem::path file = root / relative;
  std::ifstream in(file, std::ios::binary);
  if (root.empty() || !std::filesystem::is_regular_file(file) || !in)
    return reply(http::status::not_found, "not found\n", "text/plain");
  std::stringstream body;
  body << in.rdbuf();
  return reply(http::status::ok, body.str(), content_type(file));
}

// A plain HTTP connection: requests until it closes or asks for a WebSocket.
class HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(Server::Impl& server, tcp::socket socket) : server_(server), stream_(std::move(socket)) {}

  void read() {
    parser_.emplace();
    parser_->body_limit(16 * 1024);
    stream_.expires_after(30s);
    http::async_read(stream_, buffer_, *parser_,
                     [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read(ec); });
  }

 private:
  void on_read(beast::error_code ec) {
    if (ec) {
      if (!expected_end(ec)) log::debug("http: {}", ec.message());
      return;
    }
    http::request<http::string_body> req = parser_->release();
    if (websocket::is_upgrade(req)) return upgrade(std::move(req));
    auto res = std::make_shared<http::response<http::string_body>>(server_.respond(req));
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code ec, size_t) {
      if (!ec && res->keep_alive()) return self->read();
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  void upgrade(http::request<http::string_body> req) {
    std::string target(req.target());
    std::string path = target.substr(0, target.find('?'));
    std::string session;
    bool ok = path == "/ws" && !server_.stopping;
    if (auto q = target.find('?'); ok && q != std::string::npos) {
      std::string query = target.substr(q + 1);
      ok = query.rfind("session=", 0) == 0 && valid_session_name(query.substr(8));
      session = ok ? query.substr(8) : "";
    }
    if (!ok) {
      auto res = std::make_shared<http::response<http::string_body>>(http::status::bad_request, req.version());
      res->set(http::field::content_type, "text/plain");
      res->body() = "WebSocket endpoint is /ws or /ws?session=NAME, NAME 1-64 of [A-Za-z0-9_.-]\n";
      res->prepare_payload();
      res->keep_alive(false);
      http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {});
      return;
    }
    auto connection = std::make_shared<Server::Impl::Connection>(server_, stream_.release_socket(), session);
    server_.connections.insert(connection);
    connection->start(std::move(req));
  }

  Server::Impl& server_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void Server::Impl::serve_http(tcp::socket socket) {
  std::make_shared<HttpConnection>(*this, std::move(socket))->read();
}

void Server::Impl::accept() {
  acceptor.async_accept([this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec != asio::error::operation_aborted) log::warning("accept: {}", ec.message());
      if (!acceptor.is_open()) return;
    } else {
      serve_http(std::move(socket));
    }
    if (acceptor.is_open()) accept();
  });
}

void Server::Impl::shutdown() {
  if (stopping) return;
  stopping = true;
  stop_started = std::chrono::steady_clock::now();
  log::info("shutting down: closing {} client connections", connections.size());
  beast::error_code ignored;
  acceptor.close(ignored);
  signals.cancel(ignored);
  for (const auto& c : std::set<std::shared_ptr<Connection>>(connections))
    c->close(websocket::close_code::going_away, "server shutting down");
}

Server::Server(engine::Engine& engine, std::shared_ptr<const Scene> scene, ServerOptions options)
    : impl_(std::make_unique<Impl>(engine, std::move(scene), std::move(options))) {}

Server::~Server() = default;

uint16_t Server::listen() {
  beast::error_code ec;
  auto address = asio::ip::make_address(impl_->options.bind, ec);
  if (ec) throw UserError(fmt::format("--bind {}: not an IP address", impl_->options.bind));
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
  // Closing handshakes get a few seconds; then whatever is left is dropped.
  asio::steady_timer deadline(impl_->io);
  std::function<void()> watch = [&] {
    deadline.expires_after(100ms);
    deadline.async_wait([&](beast::error_code) {
      if (!impl_->stopping) return watch();
      if (impl_->connections.empty() || std::chrono::steady_clock::now() - impl_->stop_started > 3s)
        return impl_->io.stop();
      watch();
    });
  };
  watch();
  impl_->io.run();
  impl_->connections.clear();
}

void Server::stop() {
  asio::post(impl_->io, [this] { impl_->shutdown(); });
}

}  // namespace frameless::net
