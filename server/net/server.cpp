#include "net/server.h"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>

#include <chrono>
#include <deque>
#include <set>

#include "net/connection_slots.h"
#include "net/delta_stream.h"
#include "net/metrics.h"
#include "net/protocol.h"
#include "net/rate_limiter.h"
#include "net/static_files.h"
#include "net/still_renderer.h"
#include "net/view_builder.h"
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
// most 125 deltas a second (twice a 60 Hz display) instead of a stream of tiny ones, each with
// its own header (and, for JPEG, its own encoder setup), for at most this much added latency.
constexpr auto kPollInterval = 8ms;
constexpr auto kMinDeltaInterval = 8ms;
// Replies waiting to go out to one client (each answers one of its own messages); a client that
// lets more pile up is not reading, and is closed. Forwarded cameras, settings and stats never
// pile up: each kind keeps only its newest unsent message.
constexpr size_t kMaxQueuedReplies = 256;
// Stills waiting behind the one rendering, server-wide (each client has at most one).
constexpr size_t kMaxWaitingStills = 4;
// A close handshake the peer does not complete in this time ends with the socket shut, so a
// stalled client cannot hold its connection, session and View after it was closed.
constexpr auto kCloseDeadline = 2s;
constexpr auto kShutdownCloseDeadline = 500ms;
// Shutdown waits at most this long for every connection to finish.
constexpr auto kShutdownDeadline = 1s;
// Listener back-off after an accept error (EMFILE and the like): doubling from the first to the
// last, so a full descriptor table costs a few wake-ups a second, not a spin.
constexpr auto kAcceptBackoffFirst = 10ms;
constexpr auto kAcceptBackoffMax = 1000ms;
constexpr auto kAcceptLogInterval = 10s;
// HTTP: a request must arrive within this time; requests per connection are rate limited.
constexpr auto kHttpRequestTimeout = 30s;
constexpr double kHttpRequestsPerSecond = 50, kHttpRequestBurst = 100;

template <class... Ts>
struct overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
overloaded(Ts...) -> overloaded<Ts...>;

double unix_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

// Expected ends of a connection, not worth a log line.
bool expected_end(const beast::error_code& ec) {
  return ec == asio::error::operation_aborted || ec == websocket::error::closed || ec == asio::error::eof ||
         ec == asio::error::connection_reset || ec == beast::error::timeout || ec == http::error::end_of_stream ||
         ec == asio::error::broken_pipe || ec == asio::error::bad_descriptor || ec == asio::error::not_connected;
}

std::string_view sv(beast::string_view s) { return {s.data(), s.size()}; }

std::string query_of(std::string_view target) {
  auto q = target.find('?');
  return q == std::string_view::npos ? "" : std::string(target.substr(q + 1));
}

std::string path_of(std::string_view target) { return std::string(target.substr(0, target.find('?'))); }

}  // namespace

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

// One client's WebSocket: the read loop, one write in flight at a time, and the delta flow.
// Transport only: what a message means is the Session's business.
class Server::Impl::Connection : public std::enable_shared_from_this<Connection>, public SessionClient {
 public:
  Connection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot, WebSocketQuery query)
      : server_(server),
        ws_(std::move(socket)),
        slot_(std::move(slot)),
        session_name_(std::move(query.session)),
        authenticated_(server.options.access.token_matches(query.token.value_or(""))),
        rate_(server.options.limits.max_messages_per_second, server.options.limits.max_message_burst),
        poll_(server.io),
        stats_timer_(server.io),
        hello_timer_(server.io),
        still_timer_(server.io),
        close_deadline_(server.io) {}

  void start(http::request<http::string_body> req) {
    beast::get_lowest_layer(ws_).expires_never();
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& res) { res.set(http::field::server, "frameless"); }));
    // The size limit is ours to enforce (read()), so its close frame says why: Beast's own check
    // closes with an empty reason, as soon as a frame's header says it is too long. What a client
    // sends past our close is read in parts and dropped, for the close deadline at most.
    ws_.read_message_max(0);
    // Each message one frame (PROTOCOL.md, "Connection"). Beast's default cuts them into 4 KiB
    // fragments, an async write each: a 320x240 raw delta was 57 frames, which cost the clients'
    // reassembly (Python's websockets stops reading past 16 unread frames, so a client closing
    // mid-delta never reached our close answer) and the server a write per fragment.
    ws_.auto_fragment(false);
    ws_.binary(false);
    ws_.async_accept(req, [self = shared_from_this()](beast::error_code ec) {
      if (ec) return self->finish(ec);
      ++self->server_.metrics.connections_total;
      ++self->server_.metrics.clients_connected;
      self->counted_ = true;
      self->hello_timer_.expires_after(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
          std::chrono::duration<double>(self->server_.options.limits.hello_timeout_seconds)));
      self->hello_timer_.async_wait([self](beast::error_code ec) {
        if (!ec && !self->session_) self->close(websocket::close_code::policy_error, "no hello in time");
      });
      self->read();
    });
  }

  // Sends a close frame; the connection finishes when the peer answers, or at the deadline.
  void close(websocket::close_code code, const std::string& reason) {
    if (closing_) return;
    closing_ = true;
    close_reason_ = websocket::close_reason(code, reason.substr(0, 120));  // a close frame holds 123 bytes
    poll_.cancel();
    stats_timer_.cancel();
    hello_timer_.cancel();
    close_deadline_.expires_after(server_.stopping ? kShutdownCloseDeadline : kCloseDeadline);
    close_deadline_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec) return;
      beast::error_code ignored;
      beast::get_lowest_layer(self->ws_).socket().close(ignored);
      self->finish({});
    });
    if (!writing_) send_close();
  }

  // The server stopped serving: drop the connection now, without a close handshake.
  void abort() {
    beast::error_code ignored;
    beast::get_lowest_layer(ws_).socket().close(ignored);
    finish({});
  }

  // --- SessionClient ---
  void view_ready() override {
    if (closing_) return;
    stream_.reset(*session_->view());
    nlohmann::json hello = session_->hello_json();
    hello["encoding"] = to_string(format_.encoding);
    send_reply(hello);
    hello_sent_ = true;
    if (!polling_) {
      polling_ = true;
      poll();
      send_stats();
    }
  }

  void peer_camera(const nlohmann::json& camera) override {
    if (!hello_sent_) return;  // the hello it gets will carry the newest camera
    latest_camera_ = camera.dump();
    write();
  }

  void settings_changed(const nlohmann::json& settings) override {
    if (!hello_sent_) return;
    latest_settings_ = client_settings_json(settings, format_).dump();
    write();
  }

 private:
  // A message is read in parts, so one past the size limit is closed (1009) with a reason
  // before it is whole; what follows our close is read and dropped until the peer's close.
  void read() {
    ws_.async_read_some(buffer_, kReadPartBytes,
                        [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read_part(ec); });
  }

  void on_read_part(beast::error_code ec) {
    if (ec) return finish(ec);  // Beast itself closes a text frame that is not UTF-8 (1007, no reason)
    if (closing_) {
      buffer_.consume(buffer_.size());
      return read();
    }
    if (buffer_.size() > kMaxClientMessageBytes) {
      buffer_.consume(buffer_.size());
      ++server_.metrics.protocol_errors;
      close(websocket::close_code::too_big, fmt::format("a message over {} bytes", kMaxClientMessageBytes));
      return read();
    }
    if (!ws_.is_message_done()) return read();
    on_read();
  }

  void on_read() {
    std::string text = beast::buffers_to_string(buffer_.data());
    buffer_.consume(buffer_.size());
    if (!rate_.allow(std::chrono::steady_clock::now())) {
      ++server_.metrics.clients_rate_limited;
      close(websocket::close_code::policy_error,
            fmt::format("more than {:g} messages a second", server_.options.limits.max_messages_per_second));
      return read();
    }
    if (!ws_.got_text()) {
      ++server_.metrics.protocol_errors;
      close(websocket::close_code::unknown_data, "clients send text frames only");
      return read();
    }
    handle(text);
    read();
  }

  void handle(const std::string& text) {
    auto parsed = parse_client_message(text);
    if (auto* error = std::get_if<ProtocolError>(&parsed)) {
      ++server_.metrics.protocol_errors;
      if (error->kind == ProtocolError::Kind::invalid_json)
        return close(websocket::close_code::bad_payload, error->message);
      // Before a session there is no one to reply to: a hello that fails its checks closes with
      // what failed (PROTOCOL.md, "Handshake").
      if (!session_)
        return close(websocket::close_code::policy_error,
                     error->for_type == "hello" ? error->message : "the first message must be a hello");
      return send_reply(error_message(to_string(error->kind), error->message, error->field, error->for_type));
    }
    ClientMessage& message = std::get<ClientMessage>(parsed);
    if (!session_ && !std::holds_alternative<HelloMessage>(message)) {
      ++server_.metrics.protocol_errors;
      return close(websocket::close_code::policy_error, "the first message must be a hello");
    }
    // Every message type has its case here: a new one that is not handled does not compile.
    std::visit(overloaded{
                   [&](const HelloMessage& hello) { on_hello(hello); },
                   [&](const CameraMessage& camera) {
                     ++server_.metrics.camera_updates;
                     uint32_t session_sequence = session_->set_camera(this, camera);
                     stream_.camera_sent(session_sequence, camera.seq, camera.time);
                   },
                   [&](SettingsMessage settings) {
                     if (settings.isovalues) {
                       if (auto problem = session_->isovalues_problem(*settings.isovalues)) {
                         ++server_.metrics.protocol_errors;
                         send_reply(error_message(problem->code,
                                                  "settings: " + problem->path + ": " + problem->message,
                                                  "isovalues", "settings"));
                         settings.isovalues.reset();  // the rest of the message still applies
                       }
                     }
                     if (settings.encoding) format_.encoding = *settings.encoding;
                     if (settings.jpeg_quality) format_.jpeg_quality = *settings.jpeg_quality;
                     if (settings.geometry && *settings.geometry != format_.geometry) {
                       format_.geometry = *settings.geometry;
                       // What was sent without geometry is sent again with it.
                       stream_.resend_all();
                     }
                     if (auto refused = session_->apply_settings(settings)) {
                       ++server_.metrics.resizes_refused;
                       send_reply(error_message("limit", "settings: " + *refused, "width", "settings"));
                     }
                   },
                   [&](const SceneMessage& scene) {
                     ++server_.metrics.scene_switches;
                     if (auto refused = session_->switch_scene(scene.name)) {
                       ++server_.metrics.protocol_errors;
                       send_reply(error_message("bad_field", "scene: /name: " + *refused, "name", "scene"));
                     }
                   },
                   [&](const StillMessage& still) { on_still(still); },
                   [&](const AckMessage& ack) {
                     if (!stream_.ack(ack.seq)) {
                       ++server_.metrics.protocol_errors;
                       return send_reply(error_message(
                           "bad_state", fmt::format("ack: delta {} was never sent", ack.seq), "seq", "ack"));
                     }
                     write();
                   },
               },
               message);
  }

  void on_still(const StillMessage& m) {
    auto refuse = [&](const char* code, const std::string& why) {
      ++server_.metrics.stills_refused;
      send_reply(error_message(code, "still: " + why, "samples", "still"));
    };
    // A client may send it right after its hello, before the session's first View exists.
    if (!session_->ready()) return refuse("bad_state", "the session's View is still being built; ask after the hello");
    const engine::View& view = *session_->view();
    if (still_) return refuse("bad_state", "this client's last still is still being rendered");
    const uint64_t samples = uint64_t(view.width()) * uint64_t(view.height()) * uint64_t(m.samples);
    if (samples > kMaxStillSamples)
      return refuse("limit", fmt::format("{} samples per pixel at {}x{} are {} samples, over the {} a still may take; "
                                         "at most {} at this size",
                                         m.samples, view.width(), view.height(), samples, kMaxStillSamples,
                                         kMaxStillSamples / (uint64_t(view.width()) * uint64_t(view.height()))));
    StillRenderer::Request request;
    request.scene = session_->scene().scene;
    request.camera = view.camera().spec;
    request.settings.width = view.width();
    request.settings.height = view.height();
    request.settings.samples_per_pixel = m.samples;
    request.settings.shadows = session_->settings().shadows;
    // One reading of the scene clock: the time rendered is the time reported, exactly.
    const float scene_time = view.scene_time();
    request.settings.state.time = scene_time;
    request.settings.state.isovalues = session_->settings().isovalues;
    // What the still shows, sent back with its pixels.
    nlohmann::json about = camera_json(request.camera, view.camera().sequence);
    about.erase("type");
    nlohmann::json metadata = {{"type", "still"},           {"scene", session_->scene().name},
                               {"width", view.width()},     {"height", view.height()},
                               {"samples", m.samples},      {"camera", about},
                               {"scene_time", scene_time}, {"shadows", request.settings.shadows},
                               {"isovalues", session_->isovalues_json()}};
    still_ = server_.stills.submit(std::move(request), [weak = weak_from_this(), metadata](StillRenderer::Result r) mutable {
      auto self = weak.lock();
      if (!self || self->closing_) return;
      self->still_.reset();
      self->still_timer_.cancel();
      metadata["seconds"] = r.still.seconds;
      metadata["rays"] = r.still.rays.total();
      self->outgoing_still_ = still_message(metadata.dump(), r.png);
      ++self->server_.metrics.stills_rendered;
      self->write();
    });
    if (!still_) return refuse("limit", fmt::format("the server has {} stills to render; ask again in a while",
                                                    server_.stills.pending()));
    still_rows_ = view.height();
    report_still_progress();
  }

  // While a still renders, its progress every half second: what a progress bar needs.
  void report_still_progress() {
    still_timer_.expires_after(500ms);
    still_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
      if (ec || self->closing_ || !self->still_) return;
      self->latest_still_progress_ =
          nlohmann::json{{"type", "still_progress"}, {"rows_done", self->still_->rows_done.load()}, {"rows", self->still_rows_}}
              .dump();
      self->write();
      self->report_still_progress();
    });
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
    if (!authenticated_ && !(hello.token && server_.options.access.token_matches(*hello.token))) {
      ++server_.metrics.handshakes_refused;
      return close(websocket::close_code::policy_error, "a valid token is needed (URL token= or hello token)");
    }
    if (hello.encoding) format_.encoding = *hello.encoding;
    hello_timer_.cancel();
    if (server_.loading()) {
      ++server_.metrics.sessions_refused;
      // 1013, Try Again Later: nothing is wrong with the client, the scenes are not ready yet.
      return close(websocket::close_code::try_again_later, "the server is still loading its scenes");
    }
    auto joined = server_.sessions->join(session_name_, this);
    if (auto* refused = std::get_if<std::string>(&joined)) {
      ++server_.metrics.sessions_refused;
      // 1013, Try Again Later: the server is full, the client did nothing wrong.
      return close(websocket::close_code::try_again_later, *refused);
    }
    session_ = std::get<std::shared_ptr<Session>>(joined);
    server_.metrics.sessions_active = server_.sessions->size();
    if (session_->ready()) view_ready();  // otherwise the session calls it once its View is built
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
      self->latest_stats_ = nlohmann::json{{"type", "stats"},
                                           {"session_clients", self->session_->clients().size()},
                                           {"render_pixels_per_s", pixels - self->last_pixels_},
                                           {"deltas_sent", self->deltas_sent_},
                                           {"bytes_sent", self->bytes_sent_},
                                           {"camera_seq", self->session_->view()->camera().sequence}}
                                .dump();
      self->last_pixels_ = pixels;
      self->write();
      self->send_stats();
    });
  }

  void send_reply(const nlohmann::json& message) {
    if (closing_) return;
    if (replies_.size() >= kMaxQueuedReplies)
      return close(websocket::close_code::policy_error, "not reading its messages");
    replies_.push_back(message.dump());
    write();
  }

  // Starts the next write if none is in flight: replies first, then the newest forwarded
  // camera, settings and stats, then a delta when the client has room for one and something
  // changed.
  void write() {
    if (writing_ || closing_) return;
    std::optional<std::string>* latest[] = {&latest_camera_, &latest_settings_, &latest_stats_,
                                            &latest_still_progress_};
    std::string* text = nullptr;
    if (!replies_.empty()) {
      outgoing_text_ = std::move(replies_.front());
      replies_.pop_front();
      text = &outgoing_text_;
    } else {
      for (auto* slot : latest)
        if (*slot) {
          outgoing_text_ = std::move(**slot);
          slot->reset();
          text = &outgoing_text_;
          break;
        }
    }
    if (text) {
      writing_ = true;
      ws_.text(true);
      ws_.async_write(asio::buffer(*text), [self = shared_from_this()](beast::error_code ec, size_t) {
        self->on_write(ec);
      });
      return;
    }
    if (outgoing_still_) {
      writing_ = true;
      outgoing_delta_ = std::move(*outgoing_still_);
      outgoing_still_.reset();
      ws_.binary(true);
      ws_.async_write(asio::buffer(outgoing_delta_), [self = shared_from_this()](beast::error_code ec, size_t) {
        self->on_write(ec);
      });
      return;
    }
    if (!hello_sent_ || !session_->ready()) return;
    auto now = std::chrono::steady_clock::now();
    if (now - last_delta_time_ < kMinDeltaInterval) return;  // the poll timer comes back
    if (!stream_.can_send()) return;
    DeltaStats stats;
    auto delta = stream_.next(*session_->view(), session_->snapshot(), format_, unix_ms(), &stats,
                              &session_->tile_cache(), &session_->shared_deltas());
    if (!delta) return;
    writing_ = true;
    last_delta_time_ = now;
    outgoing_delta_ = std::move(*delta);
    Metrics& m = server_.metrics;
    ++m.deltas_sent;
    m.delta_bytes_sent += outgoing_delta_.size();
    m.bytes_by_encoding[size_t(format_.encoding)] += outgoing_delta_.size();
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
    if (closing_) return send_close();
    write();
  }

  void send_close() {
    if (close_sent_) return;
    close_sent_ = true;
    ws_.async_close(close_reason_, [self = shared_from_this()](beast::error_code ec) { self->finish(ec); });
  }

  // The connection is over (closed, failed, timed out, or the peer went away): leave the
  // session and give back the connection's slot, once, whichever path got here.
  void finish(beast::error_code ec) {
    if (finished_) return;
    finished_ = true;
    closing_ = true;
    poll_.cancel();
    stats_timer_.cancel();
    hello_timer_.cancel();
    still_timer_.cancel();
    close_deadline_.cancel();
    if (still_) still_->cancel = true;  // nobody to send it to
    if (ec && !expected_end(ec)) log::warning("client connection: {}", ec.message());
    if (session_) {
      server_.sessions->leave(session_, this);
      server_.metrics.sessions_active = server_.sessions->size();
      session_.reset();
    }
    if (counted_) --server_.metrics.clients_connected;
    slot_ = {};
    server_.connections.erase(shared_from_this());
  }

  Impl& server_;
  websocket::stream<beast::tcp_stream> ws_;
  ConnectionSlots::Slot slot_;
  std::string session_name_;
  bool authenticated_;
  RateLimiter rate_;
  static constexpr size_t kReadPartBytes = 16 * 1024;
  beast::flat_buffer buffer_;
  asio::steady_timer poll_, stats_timer_, hello_timer_, still_timer_, close_deadline_;
  std::shared_ptr<Session> session_;
  DeltaStream stream_;
  DeltaFormat format_;  // this client's encoding, JPEG quality, geometry
  std::deque<std::string> replies_;
  std::optional<std::string> latest_camera_, latest_settings_, latest_stats_, latest_still_progress_;
  std::shared_ptr<StillProgress> still_;  // this client's still, while it renders
  int still_rows_ = 0;
  std::optional<std::vector<uint8_t>> outgoing_still_;  // a finished still, sent before any delta
  std::string outgoing_text_;
  std::vector<uint8_t> outgoing_delta_;
  websocket::close_reason close_reason_;
  bool writing_ = false, closing_ = false, close_sent_ = false, finished_ = false, counted_ = false;
  bool hello_sent_ = false, polling_ = false;
  uint64_t deltas_sent_ = 0, bytes_sent_ = 0, last_pixels_ = 0;
  std::chrono::steady_clock::time_point last_delta_time_{};
};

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

// A plain HTTP connection: requests until it closes or asks for a WebSocket.
class Server::Impl::HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot)
      : server_(server), stream_(std::move(socket)), slot_(std::move(slot)),
        rate_(kHttpRequestsPerSecond, kHttpRequestBurst) {
    server_.http_connections.insert(this);
  }
  ~HttpConnection() { server_.http_connections.erase(this); }

  void abort() {
    beast::error_code ignored;
    stream_.socket().close(ignored);
  }

  void read() {
    parser_.emplace();
    parser_->header_limit(16 * 1024);
    parser_->body_limit(16 * 1024);
    stream_.expires_after(kHttpRequestTimeout);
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

  static std::shared_ptr<http::response<http::string_body>> refusal(const http::request<http::string_body>& req,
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

  void refuse(const http::request<http::string_body>& req, http::status status, std::string body) {
    ++server_.metrics.handshakes_refused;
    auto res = refusal(req, status, std::move(body));
    http::async_write(stream_, *res, [self = shared_from_this(), res](beast::error_code, size_t) {
      beast::error_code ignored;
      self->stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
    });
  }

  // The WebSocket handshake's checks, in order: the path and query, the server's state, the
  // Origin, a token given in the URL. A token may instead come in the hello.
  void upgrade(http::request<http::string_body> req) {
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

  Impl& server_;
  beast::tcp_stream stream_;
  ConnectionSlots::Slot slot_;
  RateLimiter rate_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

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
