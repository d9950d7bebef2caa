#include "net/websocket_connection.h"

#include <fmt/format.h>
#include <linux/sockios.h>
#include <sys/ioctl.h>

#include <boost/asio/write.hpp>

namespace frameless::net {
namespace {

using namespace std::chrono_literals;

// How often a connection looks for changed tiles when it may send, and the least time between
// two deltas to one client: changes coalesce for about this long, so a fast client gets about
// 125 deltas a second (twice a 60 Hz display) instead of a stream of tiny ones, each with its
// own header (and, for JPEG, its own encoder setup), for at most this much added latency. The
// poll is re-armed before a delta is built, so building one does not stretch the interval, and
// the least interval is a little under the poll's, so a poll on time always finds it passed.
constexpr auto kPollInterval = 8ms;
constexpr auto kMinDeltaInterval = 7ms;
// Replies waiting to go out to one client (each answers one of its own messages); a client that
// lets more pile up is not reading, and is closed. Forwarded cameras, settings and stats never
// pile up: each kind keeps only its newest unsent message.
constexpr size_t kMaxQueuedReplies = 256;
// A close handshake the peer does not complete in this time ends with the socket shut, so a
// stalled client cannot hold its connection, session and View after it was closed.
constexpr auto kCloseDeadline = 2s;
// The camera stands once no camera came for this long (a 60 Hz client sends every 17 ms); then
// a client that took JPEG while it moved gets its own encoding again, every lossy tile exact.
constexpr double kStillAfterS = 0.15;
constexpr auto kShutdownCloseDeadline = 500ms;

template <class... Ts>
struct overloaded : Ts... {
  using Ts::operator()...;
};
template <class... Ts>
overloaded(Ts...) -> overloaded<Ts...>;

double unix_ms() {
  return std::chrono::duration<double, std::milli>(std::chrono::system_clock::now().time_since_epoch()).count();
}

}  // namespace

Server::Impl::Connection::Connection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot, WebSocketQuery query)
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

void Server::Impl::Connection::start(http::request<http::string_body> req) {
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

void Server::Impl::Connection::close(websocket::close_code code, const std::string& reason) {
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

void Server::Impl::Connection::abort() {
  beast::error_code ignored;
  beast::get_lowest_layer(ws_).socket().close(ignored);
  finish({});
}

void Server::Impl::Connection::view_ready() {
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

void Server::Impl::Connection::peer_camera(const nlohmann::json& camera) {
  if (!hello_sent_) return;  // the hello it gets will carry the newest camera
  latest_camera_ = camera.dump();
  write();
}

void Server::Impl::Connection::settings_changed(const nlohmann::json& settings) {
  if (!hello_sent_) return;
  latest_settings_ = client_settings_json(settings, format_).dump();
  write();
}

void Server::Impl::Connection::read() {
  ws_.async_read_some(buffer_, kReadPartBytes,
                      [self = shared_from_this()](beast::error_code ec, size_t) { self->on_read_part(ec); });
}

void Server::Impl::Connection::on_read_part(beast::error_code ec) {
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

void Server::Impl::Connection::on_read() {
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

void Server::Impl::Connection::handle(const std::string& text) {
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
                   if (settings.lossy_while_moving) format_.lossy_while_moving = *settings.lossy_while_moving;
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
                   delivery_.acked(ack.seq, seconds_now());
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

void Server::Impl::Connection::on_still(const StillMessage& m) {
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

void Server::Impl::Connection::report_still_progress() {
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

void Server::Impl::Connection::on_hello(const HelloMessage& hello) {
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

void Server::Impl::Connection::poll() {
  poll_.expires_after(kPollInterval);
  poll_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closing_) return;
    self->poll();
    self->write();
  });
}

void Server::Impl::Connection::send_stats() {
  stats_timer_.expires_after(1s);
  stats_timer_.async_wait([self = shared_from_this()](beast::error_code ec) {
    if (ec || self->closing_) return;
    uint64_t pixels = self->session_->rendered_pixels();
    self->latest_stats_ = nlohmann::json{{"type", "stats"},
                                         {"session_clients", self->session_->clients().size()},
                                         {"render_pixels_per_s", pixels - self->last_pixels_},
                                         {"deltas_sent", self->deltas_sent_},
                                         {"bytes_sent", self->bytes_sent_},
                                         {"camera_seq", self->session_->view()->camera().sequence},
                                         {"link", self->link_report()}}
                              .dump();
    self->last_pixels_ = pixels;
    self->write();
    self->send_stats();
  });
}

nlohmann::json Server::Impl::Connection::link_report() {
  nlohmann::json report = delivery_.report(seconds_now());
  int unsent = 0;
  if (::ioctl(beast::get_lowest_layer(ws_).socket().native_handle(), SIOCOUTQ, &unsent) == 0)
    report["kernel_unsent_bytes"] = unsent;
  // What the stream chose last, and how many tiles this client holds only as JPEG stand-ins.
  report["encoding"] = to_string(last_encoding_);
  report["jpeg_quality"] = last_jpeg_quality_ > 0 ? nlohmann::json(last_jpeg_quality_) : nlohmann::json(nullptr);
  report["lossy_tiles"] = stream_.lossy_chunks();
  return report;
}

double Server::Impl::Connection::seconds_now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void Server::Impl::Connection::send_reply(const nlohmann::json& message) {
  if (closing_) return;
  if (replies_.size() >= kMaxQueuedReplies)
    return close(websocket::close_code::policy_error, "not reading its messages");
  replies_.push_back(message.dump());
  write();
}

void Server::Impl::Connection::write() {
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
  const double now_s = seconds_now();
  if (!stream_.can_send() || !delivery_.may_send(now_s)) return;  // an ack or the poll comes back
  // The camera moves while its sequence changes; it stands once none came for kStillAfter.
  const uint32_t camera_seq = session_->view()->camera().sequence;
  if (camera_seq != seen_camera_seq_) seen_camera_seq_ = camera_seq, moving_until_s_ = now_s + kStillAfterS;
  // A client that takes JPEG while moving gets it when its encoding would not fit the budget.
  const DeltaFormat moving_format{Encoding::jpeg, delivery_.moving_jpeg_quality(), format_.geometry, true};
  const bool lossy_allowed = format_.lossy_while_moving && format_.encoding != Encoding::jpeg &&
                             now_s < moving_until_s_ && delivery_.link_busy(now_s);
  DeltaStats stats;
  const size_t budget = delivery_.delta_budget_bytes(now_s);
  auto delta = stream_.next(*session_->view(), session_->snapshot(), format_, unix_ms(), &stats,
                            &session_->tile_cache(), &session_->shared_deltas(), budget,
                            lossy_allowed ? &moving_format : nullptr);
  if (!delta) return;
  last_encoding_ = stats.encoding;
  last_jpeg_quality_ = stats.jpeg_quality;
  // What that quality made of the budget chooses the next one (DeliveryPolicy).
  if (lossy_allowed && stats.encoding == Encoding::jpeg)
    delivery_.lossy_sent(stats.chunks_sent, stats.chunks_sent + stats.chunks_left, delta->size(), budget);
  writing_ = true;
  last_delta_time_ = now;
  outgoing_delta_ = std::move(*delta);
  // Nothing changed was left out: the link may have carried more than this delta asked of it.
  delivery_.sent(stream_.last_sent(), outgoing_delta_.size(), now_s, stats.chunks_left == 0);
  Metrics& m = server_.metrics;
  ++m.deltas_sent;
  m.delta_bytes_sent += outgoing_delta_.size();
  m.bytes_by_encoding[size_t(stats.encoding)] += outgoing_delta_.size();
  m.pixels_sent += stats.pixels;
  m.coalesced_chunk_updates += stats.coalesced_updates;
  ++deltas_sent_;
  bytes_sent_ += outgoing_delta_.size();
  ws_.binary(true);
  ws_.async_write(asio::buffer(outgoing_delta_), [self = shared_from_this()](beast::error_code ec, size_t) {
    self->on_write(ec);
  });
}

void Server::Impl::Connection::on_write(beast::error_code ec) {
  writing_ = false;
  if (ec) return finish(ec);
  if (closing_) return send_close();
  write();
}

void Server::Impl::Connection::send_close() {
  if (close_sent_) return;
  close_sent_ = true;
  ws_.async_close(close_reason_, [self = shared_from_this()](beast::error_code ec) { self->finish(ec); });
}

void Server::Impl::Connection::finish(beast::error_code ec) {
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

}  // namespace frameless::net
