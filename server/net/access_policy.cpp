#include "net/access_policy.h"

#include <algorithm>
#include <cctype>

#include "net/protocol.h"

namespace frameless::net {
namespace {

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = char(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// "host:port" or "[v6]:port" or "host" -> host as written ("[::1]" keeps its brackets).
std::string_view host_of(std::string_view authority) {
  if (!authority.empty() && authority.front() == '[') {
    size_t close = authority.find(']');
    return close == std::string_view::npos ? authority : authority.substr(0, close + 1);
  }
  return authority.substr(0, authority.find(':'));
}

}  // namespace

std::string token_problem(std::string_view token) {
  if (token.size() < kMinTokenLength || token.size() > kMaxTokenLength)
    return "a token is 16 to 256 characters long";
  for (char c : token)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '~' || c == '-'))
      return "a token is made of A-Z a-z 0-9 . _ ~ -";
  return "";
}

bool is_loopback_host(std::string_view host) {
  std::string h = lower(host);
  if (h == "localhost" || h == "[::1]") return true;
  // 127.0.0.0/8 in dotted-quad form only: four numbers 0-255.
  if (h.rfind("127.", 0) != 0) return false;
  int parts = 0, value = -1;
  for (char c : h + ".") {
    if (c == '.') {
      if (value < 0 || value > 255) return false;
      ++parts;
      value = -1;
    } else if (std::isdigit(static_cast<unsigned char>(c))) {
      value = (value < 0 ? 0 : value * 10) + (c - '0');
      if (value > 255) return false;
    } else {
      return false;
    }
  }
  return parts == 4;
}

bool AccessPolicy::origin_allowed(std::string_view origin, std::string_view host_header) const {
  if (origin.empty()) return true;
  if (!allowed_origins.empty()) {
    std::string o = lower(origin);
    return std::any_of(allowed_origins.begin(), allowed_origins.end(),
                       [&](const std::string& a) { return a == "*" || lower(a) == o; });
  }
  std::string o = lower(origin);
  std::string_view authority;
  if (o.rfind("http://", 0) == 0) authority = std::string_view(o).substr(7);
  else if (o.rfind("https://", 0) == 0) authority = std::string_view(o).substr(8);
  else return false;  // "null" (a file: page, a sandboxed frame) and other schemes
  if (authority.empty() || authority != lower(host_header)) return false;
  return !loopback_only || is_loopback_host(host_of(authority));
}

bool AccessPolicy::token_matches(std::string_view given) const {
  if (token.empty()) return true;
  // Every byte is compared whatever the earlier ones were; only the length can differ early,
  // and the length of a token is no secret worth guarding.
  if (given.size() != token.size()) return false;
  unsigned char diff = 0;
  for (size_t i = 0; i < token.size(); ++i) diff |= static_cast<unsigned char>(token[i] ^ given[i]);
  return diff == 0;
}

std::variant<WebSocketQuery, std::string> parse_websocket_query(std::string_view query) {
  WebSocketQuery q;
  bool have_session = false;
  while (!query.empty()) {
    size_t amp = query.find('&');
    std::string_view pair = query.substr(0, amp);
    query = amp == std::string_view::npos ? std::string_view{} : query.substr(amp + 1);
    size_t eq = pair.find('=');
    std::string_view key = pair.substr(0, eq);
    std::string_view value = eq == std::string_view::npos ? std::string_view{} : pair.substr(eq + 1);
    if (key == "session") {
      if (have_session) return std::string("session= appears twice");
      if (!valid_session_name(value)) return std::string("session NAME is 1-64 of [A-Za-z0-9_.-]");
      q.session = std::string(value);
      have_session = true;
    } else if (key == "token") {
      if (q.token) return std::string("token= appears twice");
      q.token = std::string(value);
    } else {
      return std::string("the query takes session=NAME and token=TOKEN only");
    }
  }
  return q;
}

}  // namespace frameless::net
