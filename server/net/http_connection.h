#pragma once
// A plain HTTP connection: requests until it closes or asks for a WebSocket.

#include <memory>
#include <optional>

#include "net/rate_limiter.h"
#include "net/server_impl.h"

namespace frameless::net {

class Server::Impl::HttpConnection : public std::enable_shared_from_this<HttpConnection> {
 public:
  HttpConnection(Impl& server, tcp::socket socket, ConnectionSlots::Slot slot);
  ~HttpConnection();

  void abort();

  void read();

 private:
  void on_read(beast::error_code ec);

  static std::shared_ptr<http::response<http::string_body>> refusal(const http::request<http::string_body>& req,
                                                                    http::status status, std::string body);

  void refuse(const http::request<http::string_body>& req, http::status status, std::string body);

  // The WebSocket handshake's checks, in order: the path and query, the server's state, the
  // Origin, a token given in the URL. A token may instead come in the hello.
  void upgrade(http::request<http::string_body> req);

  Impl& server_;
  beast::tcp_stream stream_;
  ConnectionSlots::Slot slot_;
  RateLimiter rate_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

}  // namespace frameless::net
