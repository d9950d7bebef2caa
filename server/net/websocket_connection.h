#pragma once
// One client's WebSocket: the read loop, one write in flight at a time, and the delta flow.
// Transport only: what a message means is the Session's business.

#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "net/delivery_policy.h"
#include "net/delta_stream.h"
#include "net/protocol.h"
#include "net/rate_limiter.h"
#include "net/server_impl.h"
#include "net/session.h"

namespace frameless::net {

class Server::Impl::Connection : public std::enable_shared_from_this<Connection>, public SessionClient {
 public:
  Connection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot, WebSocketQuery query);

  void start(http::request<http::string_body> req);

  // Sends a close frame; the connection finishes when the peer answers, or at the deadline.
  void close(websocket::close_code code, const std::string& reason);

  // The server stopped serving: drop the connection now, without a close handshake.
  void abort();

  // --- SessionClient ---
  void view_ready() override;

  void peer_camera(const nlohmann::json& camera) override;

  void settings_changed(const nlohmann::json& settings) override;

 private:
  // A message is read in parts, so one past the size limit is closed (1009) with a reason
  // before it is whole; what follows our close is read and dropped until the peer's close.
  void read();

  void on_read_part(beast::error_code ec);

  void on_read();

  void handle(const std::string& text);

  void on_still(const StillMessage& m);

  // While a still renders, its progress every half second: what a progress bar needs.
  void report_still_progress();

  void on_hello(const HelloMessage& hello);

  void poll();

  void send_stats();

  // What the delivery policy estimates of this client's link, and what the kernel holds unsent
  // (SIOCOUTQ: the window keeps it near zero; a large figure means a queue the server cannot see).
  nlohmann::json link_report();

  static double seconds_now();

  void send_reply(const nlohmann::json& message);

  // Starts the next write if none is in flight: replies first, then the newest forwarded
  // camera, settings and stats, then a delta when the client has room for one and something
  // changed.
  void write();

  void on_write(beast::error_code ec);

  void send_close();

  // The connection is over (closed, failed, timed out, or the peer went away): leave the
  // session and give back the connection's slot, once, whichever path got here.
  void finish(beast::error_code ec);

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
  DeliveryPolicy delivery_{kMaxUnackedDeltas};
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
  uint32_t seen_camera_seq_ = 0;
  double moving_until_s_ = 0.0;
  Encoding last_encoding_ = Encoding::raw;  // of the newest delta, for the stats
  int last_jpeg_quality_ = 0;               // and its quality, when JPEG
};

}  // namespace frameless::net
