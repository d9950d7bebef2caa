#pragma once
// Who may open a WebSocket: the Origin a browser sends must be allowed (so no other web page
// can drive a user's session, and DNS rebinding cannot reach a loopback server), and when the
// server has a token the client must present it, in the URL or in its hello. Pure logic, no
// networking, so every rule is unit-tested.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

namespace frameless::net {

// Tokens: 16 to 256 characters of [A-Za-z0-9._~-], so they travel in a URL unescaped.
inline constexpr size_t kMinTokenLength = 16, kMaxTokenLength = 256;
// Empty when the token is acceptable, else what is wrong with it.
std::string token_problem(std::string_view token);

struct AccessPolicy {
  // Exact origins ("https://viz.example.org", "http://127.0.0.1:8080"); "*" allows any. Empty:
  // only the server's own origin, i.e. the Origin's host and port equal the request's Host, and,
  // when the server listens on loopback only, that host is a loopback name.
  std::vector<std::string> allowed_origins;
  bool loopback_only = true;
  std::string token;  // empty: no token needed

  // A request without an Origin header comes from a program, not a web page: allowed (the token,
  // where there is one, guards it).
  bool origin_allowed(std::string_view origin, std::string_view host_header) const;
  bool token_required() const { return !token.empty(); }
  // Constant time in the length of `given` for a token of the same length.
  bool token_matches(std::string_view given) const;
};

// The query of /ws: `session=NAME` and `token=TOKEN`, each at most once, nothing else.
struct WebSocketQuery {
  std::string session;  // empty: a private session
  std::optional<std::string> token;
};
// The parsed query, or what is wrong with it.
std::variant<WebSocketQuery, std::string> parse_websocket_query(std::string_view query);

// True for localhost, 127.0.0.0/8 and ::1 (as Host names them: "[::1]").
bool is_loopback_host(std::string_view host);

}  // namespace frameless::net
